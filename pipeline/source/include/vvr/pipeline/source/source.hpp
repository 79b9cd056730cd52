#pragma once

// Where frames come from. One interface for files, synthetic scenes and
// cameras; open_source() parses the input syntax shared by every command:
//   PATH                              a video file or an image sequence (dir/frame_%04d.png)
//   synthetic:NAME[?key=value&...]    a synthetic scene (synthetic.hpp)
//   v4l2:/dev/videoN, v4l2:auto       a V4L2 camera (v4l2.hpp); auto: the first one that opens
//   rtsp://, rtsps://, http(s)://     a network camera (network.hpp)
//   recordings:DIR?source=ID&from=&to=  a source's recording (recording.hpp)

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"
#include "vvr/pipeline/source/frame.hpp"
#include "vvr/pipeline/source/packets.hpp"

namespace vvr::pipeline {

struct SourceInfo {
    std::string name;  // the input as the user gave it
    int width = 0;     // frame size as the source delivers it
    int height = 0;
    double fps = 0.0;
    std::optional<std::int64_t> frame_count;  // when known (files, scenes; not when looping)
    bool live = false;  // frames arrive at their own pace and are dropped when the pipeline lags
    // Frames in one pass of a file or scene, when known, looping or not (the
    // replay scrubber's range).
    std::optional<std::int64_t> pass_frames;
    bool seekable = false;  // seek() works
};

// Thread-compatible: one thread (the pipeline's source thread) calls next().
class Source {
  public:
    virtual ~Source() = default;

    virtual const SourceInfo& info() const = 0;

    // The next frame at the source's size, with seq and timestamp_s set;
    // std::nullopt at the end of the stream (a clean end, not an error).
    // An error names the source and the frame.
    virtual Result<std::optional<Frame>> next() = 0;

    // Makes the next frame the one at `position` (frames from the start of a
    // pass, in [0, pass_frames)); seq goes on from `position`. Files re-read
    // from the nearest keyframe before it. Sources that cannot seek say so.
    virtual Status seek(std::int64_t position);

    // Frames the source received but skipped as unusable (a corrupt MJPEG
    // image from a camera). Thread-safe: the pipeline's stats read it while
    // the source thread calls next().
    virtual std::uint64_t corrupt_frames() const { return 0; }

    // Hands each encoded packet of the video, as it arrives, to `sink` (on
    // the thread that calls next()), for recording without re-encoding (a
    // V4L2 camera's raw frames are encoded to JPEG for it). False for sources
    // that have none to give (scenes, files read through OpenCV, recordings).
    virtual bool set_packet_sink(PacketSink /*sink*/) { return false; }
};

// True on a thread that reads a source once whoever runs the thread asks it
// to stop (a pipeline's source thread: SourceStopScope). A source that waits
// long for a frame (a camera, up to its no-signal time) waits in short slices
// and ends its stream when this says so.
bool source_stop_requested();

// While it lives, source_stop_requested() on this thread reads `stop`.
class SourceStopScope {
  public:
    explicit SourceStopScope(const std::atomic<bool>& stop);
    ~SourceStopScope();
    SourceStopScope(const SourceStopScope&) = delete;
    SourceStopScope& operator=(const SourceStopScope&) = delete;

  private:
    const std::atomic<bool>* previous_;
};

Result<std::unique_ptr<Source>> open_source(std::string_view input,
                                            const config::InputSettings& settings);

// v4l2:… inputs: devices, which callers should open once (opening streams them).
bool is_device_input(std::string_view input);
// Its syntax alone, without opening it.
Status check_device_input(std::string_view input);

// Cameras, on a device or on the network: live, opened once by whoever
// reads them (opening may take up to a timeout), reopened when they fail.
bool is_live_input(std::string_view input);
// Its syntax alone (a device path, a URL), without opening it.
Status check_live_input(std::string_view input, const config::InputSettings& settings);
// The input as it may be shown: a URL's password masked.
std::string display_input(std::string_view input);

// A short name for an input that may go into ids and file names
// ([A-Za-z0-9_-]{1,32}): a scene's name, a recording's source, a file's,
// device's or URL path's last stem, other characters made '-'; empty when
// nothing is left.
std::string input_id(std::string_view input);

// The pieces of open_source(), for tests and for callers that know the kind.
Result<std::unique_ptr<Source>> open_file_source(const std::string& path,
                                                 const config::InputSettings& settings);
Result<std::unique_ptr<Source>> open_synthetic_source(std::string_view spec,
                                                      const config::InputSettings& settings);

}  // namespace vvr::pipeline
