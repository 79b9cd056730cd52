#pragma once

// Continuous recording of one source's encoded video into Matroska segments,
// remuxed without re-encoding (a network camera's packets as they came).
//
// A segment starts at a keyframe, once the one before has lasted segment_s;
// its name is its start's wall time, DIR/20261224T235657.123Z.mkv. Clusters
// are at most one second long and every packet is written through, so a
// segment cut short by a crash or a power loss reads up to its last whole
// cluster (Matroska needs no index at its end to be read). Each closed
// segment adds a line to DIR/index.jsonl ({"file", "start_unix_ms",
// "end_unix_ms", "bytes", "packets"}); the oldest segments are deleted first
// while the source's segments are older than retain_hours or larger than
// retain_bytes together.
//
// push() never blocks: packets wait in a bounded queue for the writer
// thread; when it is full (the disk is too slow) or a write fails (the disk
// is full), recording stops with the reason in stats() and the packets are
// counted as dropped, and the caller's stream goes on.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vvr/config/result.hpp"
#include "vvr/pipeline/source/packets.hpp"

namespace vvr::pipeline {

struct RecordOptions {
    std::filesystem::path dir;  // the source's own folder
    double segment_s = 60.0;
    double retain_hours = 24.0;
    std::uint64_t retain_bytes = 0;  // 0: no limit by size
    int queue = 512;                 // packets waiting for the writer
};

// One segment as the index and the folder know it.
struct Segment {
    std::string file;  // name in the folder
    std::int64_t start_unix_ms = 0;
    std::int64_t end_unix_ms = 0;
    std::uint64_t bytes = 0;
    std::uint64_t packets = 0;
};

struct RecorderStats {
    bool recording = false;           // false once stopped by a failure
    std::string reason;               // why it stopped
    std::uint64_t segments = 0;       // closed since start
    std::uint64_t deleted = 0;        // segments deleted by retention since start
    std::uint64_t bytes_written = 0;  // since start
    std::uint64_t packets_written = 0;
    std::uint64_t packets_dropped = 0;
};

class Recorder {
  public:
    // Creates the folder; a folder that cannot be made or written is an error naming it.
    static Result<std::unique_ptr<Recorder>> start(RecordOptions options);
    ~Recorder();  // closes the open segment (its index line written) and joins the writer
    Recorder(const Recorder&) = delete;
    Recorder& operator=(const Recorder&) = delete;

    void push(const EncodedPacket& packet);
    RecorderStats stats() const;

  private:
    struct State;
    explicit Recorder(std::unique_ptr<State> state);
    std::unique_ptr<State> state_;
};

// The segments of a source's folder, oldest first: those of its index, and
// any segment the index does not list (one that was being written at a
// crash), with its end read from the file.
std::vector<Segment> list_segments(const std::filesystem::path& dir);

}  // namespace vvr::pipeline
