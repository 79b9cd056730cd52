#pragma once

// A time range of a source's recording as one Matroska file, made as it is
// read (an export: the daemon's GET /api/recordings/ID/clip.mkv). The
// segments that overlap [from, to] are remuxed without re-encoding onto one
// timeline that starts at 0, from the last keyframe at or before `from` (the
// clip must decode from its first frame) to the last packet before `to`. A
// segment whose stream differs from the first's (the camera changed its
// codec or size) ends the clip before it: one Matroska track has one format.
// Memory stays bounded by a group of pictures and what read() is asked for.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "vvr/config/result.hpp"
#include "vvr/pipeline/source/recording.hpp"

namespace vvr::pipeline {

class ClipReader {
  public:
    // `segments` as list_segments() or Recorder::segments() gives them.
    // Errors: none of them overlaps the range (usage), the first cannot be
    // read (input).
    static Result<std::unique_ptr<ClipReader>> open(const std::filesystem::path& dir,
                                                    const std::vector<Segment>& segments,
                                                    std::int64_t from_unix_ms,
                                                    std::int64_t to_unix_ms);
    ~ClipReader();
    ClipReader(const ClipReader&) = delete;
    ClipReader& operator=(const ClipReader&) = delete;

    // Appends the clip's next bytes to `out`, about `want` of them or the
    // rest; false once the clip is whole (its last bytes are in `out`).
    Result<bool> read(std::string& out, std::size_t want);

    // After the first packet: the wall time of the clip's first frame.
    std::int64_t start_unix_ms() const;
    std::uint64_t packets() const;  // written so far

    struct State;  // clip.cpp's

  private:
    explicit ClipReader(std::unique_ptr<State> state);
    std::unique_ptr<State> state_;
};

}  // namespace vvr::pipeline
