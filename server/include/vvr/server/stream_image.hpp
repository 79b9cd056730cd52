#pragma once

// One rendered image of a source: encoded once, shared read-only by every
// client that watches the source (STYLE.md: one latest-image slot).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace vvr::server {

struct StreamImage {
    std::size_t source = 0;  // index in the daemon's sources
    std::uint64_t seq = 0;   // per source, from 1
    std::vector<std::uint8_t> jpeg;
    int width = 0;
    int height = 0;
    bool preview = false;  // cast at the preview scale while the view changes
    // The JSON text message sent before the image (the protocol's "image"
    // message; web/app.js reads it).
    std::string metadata;
    // A wall tile's newest video frame (JPEG), sent after its horseshoe.
    std::vector<std::uint8_t> frame_jpeg;
};

using StreamImagePtr = std::shared_ptr<const StreamImage>;

}  // namespace vvr::server
