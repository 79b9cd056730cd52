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
// retain_bytes together, or while every recorder of a RecordingBudget
// together is over its size.
//
// push() never blocks: packets wait in a bounded queue for the writer
// thread; when it is full (the disk is too slow) or a write fails (the disk
// is full), recording stops with the reason in stats(), the open segment is
// closed, the packets are counted as dropped, and the caller's stream goes
// on. resume_after_s later recording starts again, in a new segment at the
// next keyframe (and stops again if the disk still fails).

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vvr/config/result.hpp"
#include "vvr/pipeline/source/packets.hpp"
#include "vvr/pipeline/source/recording.hpp"

namespace vvr::pipeline {

// A size limit for several recorders together (a daemon's recordings of all
// its sources): after any of them closes a segment, the oldest segment of
// them all is deleted while they are over it, each recorder keeping its
// newest. Shared by the recorders it is given to; outlives them.
class RecordingBudget {
  public:
    explicit RecordingBudget(std::uint64_t bytes);
    ~RecordingBudget();
    RecordingBudget(const RecordingBudget&) = delete;
    RecordingBudget& operator=(const RecordingBudget&) = delete;

    std::uint64_t bytes() const;

    struct Shared;  // recorder.cpp's
    Shared& shared() { return *shared_; }

  private:
    std::unique_ptr<Shared> shared_;
};

struct RecordOptions {
    std::filesystem::path dir;  // the source's own folder
    double segment_s = 60.0;
    double retain_hours = 24.0;
    std::uint64_t retain_bytes = 0;           // 0: no limit by size
    int queue = 512;                          // packets waiting for the writer
    std::shared_ptr<RecordingBudget> budget;  // optional: a limit shared with other recorders
    double resume_after_s = 30.0;             // after a stop, recording tries again this much later
};

struct RecorderStats {
    bool recording = false;           // false once stopped by a failure
    std::string reason;               // why it stopped
    std::uint64_t segments = 0;       // closed since start
    std::uint64_t deleted = 0;        // segments deleted by retention since start
    std::uint64_t bytes_written = 0;  // since start
    std::uint64_t packets_written = 0;
    std::uint64_t packets_dropped = 0;
    std::uint64_t resumed = 0;  // times recording started again after a stop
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
    // The source's segments, oldest first, the one being written last.
    std::vector<Segment> segments() const;

    struct State;  // recorder.cpp's

  private:
    explicit Recorder(std::unique_ptr<State> state);
    std::unique_ptr<State> state_;
};

}  // namespace vvr::pipeline
