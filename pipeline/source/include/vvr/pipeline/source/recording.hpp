#pragma once

// A source's recording as it lies on disk, and reading it back as a source.
//
// A recording folder holds Matroska segments named by their start's wall
// time (20261224T235657.123Z.mkv, which sorts as recorded) and an index,
// index.jsonl, of one line per closed segment: {"file", "start_unix_ms",
// "end_unix_ms", "bytes", "packets"}. The recorder (pipeline/record) writes
// them; a segment cut short by a crash is not in the index but still reads
// up to its cut.
//
// The input recordings:DIR?source=ID&from=TIME&to=TIME reads source ID's
// folder DIR/ID from `from` to `to` (both optional; TIME as parse_wall_time
// takes it), across its segments in order; each frame's timestamp_s is the
// Unix time it was recorded at (camera_clock set).

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"
#include "vvr/pipeline/source/source.hpp"

namespace vvr::pipeline {

// One segment as the index and the folder know it.
struct Segment {
    std::string file;  // name in the folder
    std::int64_t start_unix_ms = 0;
    std::int64_t end_unix_ms = 0;
    std::uint64_t bytes = 0;
    std::uint64_t packets = 0;
    bool writing = false;  // a recorder's open segment: its end and size grow
};

// The segments of a source's folder, oldest first: those of its index, and
// any segment the index does not list (one that was being written at a
// crash), with its end read from the file.
std::vector<Segment> list_segments(const std::filesystem::path& dir);

inline constexpr const char* kIndexFile = "index.jsonl";

// A segment's file name for its start, and its index line (without '\n').
std::string segment_file_name(std::int64_t start_unix_ms);
std::string index_line(const Segment& segment);

// Wall-clock times as inputs and the HTTP API take them: ISO 8601
// ("2026-12-24T23:56:57Z", "2026-12-24T23:56:57.250+01:00"; a time without
// a zone is UTC) or Unix milliseconds ("1798156617000"). std::nullopt for
// anything else.
std::optional<std::int64_t> parse_wall_time(std::string_view text);
// 2026-12-24T23:56:57.123Z
std::string format_wall_time(std::int64_t unix_ms);

struct RecordingInput {
    std::filesystem::path dir;  // the recordings' folder (/recordings/dir): a folder per source
    std::string source;
    std::optional<std::int64_t> from_unix_ms;
    std::optional<std::int64_t> to_unix_ms;

    std::filesystem::path source_dir() const { return dir / source; }
};

bool is_recording_input(std::string_view input);
// Its syntax (an error names the part that is wrong), without opening it.
Result<RecordingInput> parse_recording_input(std::string_view input);

// Frames of the segments that overlap [from, to], in order, from the first
// at or after `from` to the last before `to`. An error when no segment does.
Result<std::unique_ptr<Source>> open_recording_source(const RecordingInput& input,
                                                      const config::InputSettings& settings);

}  // namespace vvr::pipeline
