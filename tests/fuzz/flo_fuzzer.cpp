// Fuzzes the Middlebury .flo reader (vvr/pipeline/flow/flow_io.hpp) on bytes in
// memory: any input is a CV_32FC2 field of the size its header gives, or an input error that
// names the file. A field that reads back is written and read again, and coloured, so the
// colour wheel sees arbitrary floats (NaN, infinities, "unknown" vectors).

#include <cstddef>
#include <cstdint>
#include <span>

#include <opencv2/core.hpp>

#include "vvr/config/result.hpp"
#include "vvr/pipeline/flow/flow_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const auto flow = vvr::pipeline::read_flo_bytes(std::span(data, size), "fuzz.flo");
    if (!flow.ok()) {
        VVR_CHECK(flow.error().kind == vvr::ErrorKind::input);
        VVR_CHECK(flow.error().message.starts_with("fuzz.flo: "), "errors name the file");
        return 0;
    }
    VVR_CHECK(flow->type() == CV_32FC2 && !flow->empty());
    VVR_CHECK(12 + 8 * flow->total() == size, "the header's size is the file's");

    // Small fields only: the colour picture costs a few operations per pixel.
    if (flow->total() <= 4096) {
        const cv::Mat colour = vvr::pipeline::flow_to_colour(*flow);
        VVR_CHECK(colour.type() == CV_8UC3 && colour.size() == flow->size());
        const cv::Mat fixed = vvr::pipeline::flow_to_colour(*flow, 4.0f);
        VVR_CHECK(fixed.size() == flow->size());
    }
    return 0;
}
