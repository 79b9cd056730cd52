// Recordings on disk and reading them back (recording.hpp).

#include "vvr/pipeline/source/recording.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdio>
#include <ctime>
#include <fstream>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "ffmpeg_stream.hpp"
#include "vvr/config/daemon.hpp"

namespace vvr::pipeline {
namespace {

namespace fs = std::filesystem;

constexpr std::string_view kPrefix = "recordings:";

// The start time a segment's name says; std::nullopt for other names.
std::optional<std::int64_t> start_of(const std::string& name) {
    std::tm tm{};
    int ms = 0;
    char z = 0;
    if (name.size() != 24 || !name.ends_with("Z.mkv") ||
        std::sscanf(name.c_str(), "%4d%2d%2dT%2d%2d%2d.%3d%c", &tm.tm_year, &tm.tm_mon, &tm.tm_mday,
                    &tm.tm_hour, &tm.tm_min, &tm.tm_sec, &ms, &z) != 8 ||
        z != 'Z') {
        return std::nullopt;
    }
    tm.tm_year -= 1900;
    tm.tm_mon -= 1;
    return static_cast<std::int64_t>(timegm(&tm)) * 1000 + ms;
}

nlohmann::json to_json(const Segment& s) {
    return {{"file", s.file},
            {"start_unix_ms", s.start_unix_ms},
            {"end_unix_ms", s.end_unix_ms},
            {"bytes", s.bytes},
            {"packets", s.packets}};
}

// The end of a segment the index does not know (cut short by a crash): its
// last packet that reads.
Segment scan_segment(const fs::path& path, std::int64_t start_ms) {
    Segment s;
    s.file = path.filename().string();
    s.start_unix_ms = start_ms;
    s.end_unix_ms = start_ms;
    std::error_code ec;
    s.bytes = fs::file_size(path, ec);
    AVFormatContext* in = nullptr;
    if (avformat_open_input(&in, path.c_str(), nullptr, nullptr) < 0) return s;
    AVPacket* pkt = av_packet_alloc();
    while (pkt && av_read_frame(in, pkt) >= 0) {
        const std::int64_t ts = pkt->pts != AV_NOPTS_VALUE ? pkt->pts : pkt->dts;
        if (ts != AV_NOPTS_VALUE) {
            const AVRational tb = in->streams[pkt->stream_index]->time_base;
            s.end_unix_ms =
                std::max(s.end_unix_ms, start_ms + av_rescale_q(ts + pkt->duration, tb, {1, 1000}));
        }
        ++s.packets;
        av_packet_unref(pkt);
    }
    av_packet_free(&pkt);
    avformat_close_input(&in);
    return s;
}

// Digits [at, at + n) of `s` as a number; std::nullopt unless all are digits.
std::optional<int> digits(std::string_view s, std::size_t at, std::size_t n) {
    if (at + n > s.size()) return std::nullopt;
    int v = 0;
    for (std::size_t i = at; i < at + n; ++i) {
        if (!std::isdigit(static_cast<unsigned char>(s[i]))) return std::nullopt;
        v = v * 10 + (s[i] - '0');
    }
    return v;
}

}  // namespace

// 20261224T235657.123Z.mkv: sorts as it was recorded.
std::string segment_file_name(std::int64_t unix_ms) {
    const std::time_t t = static_cast<std::time_t>(unix_ms / 1000);
    std::tm tm{};
    gmtime_r(&t, &tm);
    char text[64];
    std::snprintf(text, sizeof text, "%04d%02d%02dT%02d%02d%02d.%03dZ.mkv", tm.tm_year + 1900,
                  tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                  static_cast<int>(unix_ms % 1000));
    return text;
}

std::string index_line(const Segment& segment) { return to_json(segment).dump(); }

std::vector<Segment> list_segments(const fs::path& dir) {
    std::vector<Segment> out;
    std::ifstream index(dir / kIndexFile);
    for (std::string line; std::getline(index, line);) {
        try {
            const auto j = nlohmann::json::parse(line);
            Segment s;
            s.file = j.at("file").get<std::string>();
            s.start_unix_ms = j.at("start_unix_ms").get<std::int64_t>();
            s.end_unix_ms = j.at("end_unix_ms").get<std::int64_t>();
            s.bytes = j.at("bytes").get<std::uint64_t>();
            s.packets = j.at("packets").get<std::uint64_t>();
            if (start_of(s.file) && fs::exists(dir / s.file)) out.push_back(std::move(s));
        } catch (const nlohmann::json::exception&) {
            // A line cut short by a crash: the segment is found again below.
        }
    }
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
        const std::string name = entry.path().filename().string();
        const auto start = start_of(name);
        if (!start ||
            std::any_of(out.begin(), out.end(), [&](const Segment& s) { return s.file == name; })) {
            continue;
        }
        out.push_back(scan_segment(entry.path(), *start));
    }
    std::sort(out.begin(), out.end(),
              [](const Segment& a, const Segment& b) { return a.file < b.file; });
    return out;
}

std::optional<std::int64_t> parse_wall_time(std::string_view text) {
    if (text.empty() || text.size() > 40) return std::nullopt;
    if (std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; })) {
        std::int64_t ms = 0;
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), ms);
        if (ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
        return ms;
    }
    // YYYY-MM-DDTHH:MM:SS[.fff][Z|+hh:mm|-hh:mm]
    const auto year = digits(text, 0, 4), month = digits(text, 5, 2), day = digits(text, 8, 2),
               hour = digits(text, 11, 2), minute = digits(text, 14, 2),
               second = digits(text, 17, 2);
    if (!year || !month || !day || !hour || !minute || !second || text[4] != '-' ||
        text[7] != '-' || (text[10] != 'T' && text[10] != 't' && text[10] != ' ') ||
        text[13] != ':' || text[16] != ':') {
        return std::nullopt;
    }
    if (*month < 1 || *month > 12 || *day < 1 || *day > 31 || *hour > 23 || *minute > 59 ||
        *second > 60) {
        return std::nullopt;
    }
    std::size_t at = 19;
    int ms = 0;
    if (at < text.size() && text[at] == '.') {
        ++at;
        int scale = 100;
        const std::size_t first = at;
        while (at < text.size() && std::isdigit(static_cast<unsigned char>(text[at]))) {
            ms += (text[at] - '0') * scale;
            scale /= 10;
            ++at;
        }
        if (at == first) return std::nullopt;
    }
    std::int64_t offset_min = 0;
    if (at < text.size()) {
        const char zone = text[at];
        if ((zone == 'Z' || zone == 'z') && at + 1 == text.size()) {
            // UTC
        } else if (zone == '+' || zone == '-' || zone == ' ') {
            // A '+' in a URL's query arrives as a space.
            const auto oh = digits(text, at + 1, 2), om = digits(text, at + 4, 2);
            if (!oh || !om || text.size() != at + 6 || text[at + 3] != ':' || *oh > 23 ||
                *om > 59) {
                return std::nullopt;
            }
            offset_min = (zone == '-' ? -1 : 1) * (*oh * 60 + *om);
        } else {
            return std::nullopt;
        }
    }
    std::tm tm{};
    tm.tm_year = *year - 1900;
    tm.tm_mon = *month - 1;
    tm.tm_mday = *day;
    tm.tm_hour = *hour;
    tm.tm_min = *minute;
    tm.tm_sec = *second;
    const std::int64_t utc = static_cast<std::int64_t>(timegm(&tm));
    return (utc - offset_min * 60) * 1000 + ms;
}

std::string format_wall_time(std::int64_t unix_ms) {
    const std::int64_t s = unix_ms >= 0 ? unix_ms / 1000 : (unix_ms - 999) / 1000;
    const std::time_t t = static_cast<std::time_t>(s);
    std::tm tm{};
    gmtime_r(&t, &tm);
    char text[64];
    std::snprintf(text, sizeof text, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                  tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                  static_cast<int>(unix_ms - s * 1000));
    return text;
}

bool is_recording_input(std::string_view input) { return input.starts_with(kPrefix); }

Result<RecordingInput> parse_recording_input(std::string_view input) {
    const std::string whole(input);
    const auto bad = [&](const std::string& why) {
        return usage_error(whole + ": " + why +
                           "; expected recordings:DIR?source=ID[&from=TIME][&to=TIME], TIME as "
                           "2026-12-24T23:56:57Z or Unix milliseconds");
    };
    if (!is_recording_input(input)) return bad("not a recording");
    std::string_view rest = input.substr(kPrefix.size());
    const std::size_t q = rest.find('?');
    RecordingInput out;
    out.dir = std::string(rest.substr(0, q));
    if (out.dir.empty()) return bad("no folder");
    std::string_view query = q == std::string_view::npos ? std::string_view() : rest.substr(q + 1);
    while (!query.empty()) {
        const std::size_t amp = query.find('&');
        const std::string_view pair = query.substr(0, amp);
        query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
        const std::size_t eq = pair.find('=');
        const std::string key(pair.substr(0, eq));
        const std::string value(eq == std::string_view::npos ? "" : pair.substr(eq + 1));
        if (key == "source") {
            if (!config::valid_source_id(value))
                return bad("source \"" + value + "\" is not a source id");
            out.source = value;
        } else if (key == "from" || key == "to") {
            const auto t = parse_wall_time(value);
            if (!t) return bad(key + " \"" + value + "\" is not a time");
            (key == "from" ? out.from_unix_ms : out.to_unix_ms) = *t;
        } else {
            return bad("unknown parameter \"" + key + "\"");
        }
    }
    if (out.source.empty()) return bad("no source");
    if (out.from_unix_ms && out.to_unix_ms && *out.to_unix_ms <= *out.from_unix_ms)
        return bad("to is not after from");
    return out;
}

namespace {

// The frames of a recording's segments in order (recording.hpp). A segment
// that cannot be read is skipped with a warning: one damaged file does not
// end a review.
class RecordingSource final : public Source {
  public:
    static Result<std::unique_ptr<Source>> open(const RecordingInput& input,
                                                const config::InputSettings& settings) {
        const fs::path dir = input.source_dir();
        std::error_code ec;
        if (!fs::is_directory(dir, ec)) {
            return input_error(dir.string() + ": no such folder (no recording of source " +
                               input.source + ")");
        }
        const std::int64_t from = input.from_unix_ms.value_or(INT64_MIN);
        const std::int64_t to = input.to_unix_ms.value_or(INT64_MAX);
        const std::vector<Segment> all = list_segments(dir);
        std::vector<Segment> overlapping;
        for (const Segment& s : all) {
            if (s.end_unix_ms >= from && s.start_unix_ms <= to) overlapping.push_back(s);
        }
        if (overlapping.empty()) {
            std::string span = "it holds no segments";
            if (!all.empty()) {
                span = "it holds " + format_wall_time(all.front().start_unix_ms) + " to " +
                       format_wall_time(all.back().end_unix_ms);
            }
            return input_error(dir.string() + ": no recording between " +
                               (input.from_unix_ms ? format_wall_time(from) : "the start") +
                               " and " + (input.to_unix_ms ? format_wall_time(to) : "the end") +
                               "; " + span);
        }
        auto source = std::unique_ptr<RecordingSource>(
            new RecordingSource(dir, std::move(overlapping), from, to));
        if (Status s = source->open_next(); !s) return s.error();
        if (!source->stream_) {
            return input_error(dir.string() + ": none of its segments between " +
                               format_wall_time(source->segments_.front().start_unix_ms) + " and " +
                               format_wall_time(source->segments_.back().end_unix_ms) + " reads");
        }
        source->info_.name = "recordings:" + input.dir.string() + "?source=" + input.source;
        source->info_.width = source->stream_->decoder()->width;
        source->info_.height = source->stream_->decoder()->height;
        source->info_.fps =
            source->stream_->fps() > 0.0 ? source->stream_->fps() : settings.fallback_fps;
        std::unique_ptr<Source> out = std::move(source);
        return out;
    }

    const SourceInfo& info() const override { return info_; }

    Result<std::optional<Frame>> next() override {
        while (stream_ || next_ < segments_.size()) {
            if (!stream_) {
                if (Status s = open_next(); !s) return s.error();
                continue;
            }
            auto decoded = stream_->next(corrupt_);
            if (!decoded) {
                spdlog::warn("{}: {}; going on with the next segment", info_.name,
                             decoded.error().message);
                stream_.reset();
                continue;
            }
            if (!*decoded) {
                stream_.reset();
                continue;
            }
            const std::int64_t wall_ms =
                start_ms_ + static_cast<std::int64_t>(std::llround((*decoded)->media_s * 1000.0));
            if (wall_ms < from_ms_) continue;
            if (wall_ms > to_ms_) break;
            Frame frame;
            frame.colour = std::move((*decoded)->bgr);
            if (frame.colour.cols != info_.width || frame.colour.rows != info_.height) {
                // The camera changed its size between segments: the source keeps its first.
                cv::resize(frame.colour, frame.colour, cv::Size(info_.width, info_.height), 0, 0,
                           cv::INTER_AREA);
            }
            cv::cvtColor(frame.colour, frame.grey, cv::COLOR_BGR2GRAY);
            frame.seq = seq_++;
            frame.timestamp_s = static_cast<double>(wall_ms) / 1000.0;
            frame.camera_clock = true;
            frame.ingest = Clock::now();
            return std::optional<Frame>(std::move(frame));
        }
        stream_.reset();
        next_ = segments_.size();
        return std::optional<Frame>{};
    }

    std::uint64_t corrupt_frames() const override { return corrupt_.load(); }

  private:
    RecordingSource(fs::path dir, std::vector<Segment> segments, std::int64_t from, std::int64_t to)
        : dir_(std::move(dir)), segments_(std::move(segments)), from_ms_(from), to_ms_(to) {}

    // The next segment that opens (a segment that does not is skipped).
    Status open_next() {
        while (next_ < segments_.size()) {
            const Segment& s = segments_[next_++];
            const std::string path = (dir_ / s.file).string();
            auto stream = detail::Stream::open(path, path, config::NetworkSettings{});
            if (!stream) {
                spdlog::warn("{}: skipped: {}", path, stream.error().message);
                continue;
            }
            stream_ = std::move(stream).value();
            start_ms_ = s.start_unix_ms;
            // Into a segment by its cues rather than by decoding up to `from`
            // (a segment cut by a crash has none: it is decoded).
            if (from_ms_ > start_ms_ + 1000)
                stream_->seek_before(static_cast<double>(from_ms_ - start_ms_) / 1000.0);
            return {};
        }
        return {};
    }

    fs::path dir_;
    std::vector<Segment> segments_;
    std::int64_t from_ms_;
    std::int64_t to_ms_;
    std::size_t next_ = 0;
    std::unique_ptr<detail::Stream> stream_;
    std::int64_t start_ms_ = 0;
    SourceInfo info_;
    std::int64_t seq_ = 0;
    std::atomic<std::uint64_t> corrupt_{0};
};

}  // namespace

Result<std::unique_ptr<Source>> open_recording_source(const RecordingInput& input,
                                                      const config::InputSettings& settings) {
    return RecordingSource::open(input, settings);
}

}  // namespace vvr::pipeline
