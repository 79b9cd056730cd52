// Network cameras through libavformat and libavcodec (network.hpp).

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>

#include <spdlog/spdlog.h>
#include <opencv2/imgproc.hpp>

#include "ffmpeg_stream.hpp"
#include "vvr/config/config.hpp"
#include "vvr/pipeline/source/network.hpp"

namespace vvr::pipeline {
namespace {

using namespace detail;

// The parts of scheme://[user[:password]@]host[:port][/path...].
struct UrlParts {
    std::string scheme;  // lower case
    std::string user;
    std::optional<std::string> password;
    std::string rest;  // host, port, path and query
};

std::optional<UrlParts> split_url(std::string_view url) {
    const std::size_t colon = url.find("://");
    if (colon == std::string_view::npos || colon == 0) return std::nullopt;
    UrlParts p;
    p.scheme = lower(url.substr(0, colon));
    std::string_view after = url.substr(colon + 3);
    // The user part ends at the last '@' before the path: a password may hold '@'.
    const std::size_t path = after.find_first_of("/?#");
    const std::string_view authority = after.substr(0, path);
    const std::size_t at = authority.rfind('@');
    if (at != std::string_view::npos) {
        const std::string_view userinfo = authority.substr(0, at);
        const std::size_t sep = userinfo.find(':');
        p.user = std::string(userinfo.substr(0, sep));
        if (sep != std::string_view::npos) p.password = std::string(userinfo.substr(sep + 1));
        after.remove_prefix(at + 1);
    }
    p.rest = std::string(after);
    return p;
}

// RFC 3986 percent-encoding of everything but the unreserved characters.
std::string percent_encode(std::string_view s) {
    static constexpr char kHex[] = "0123456789ABCDEF";
    std::string out;
    for (const unsigned char c : s) {
        if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~') {
            out += static_cast<char>(c);
        } else {
            out += '%';
            out += kHex[c >> 4];
            out += kHex[c & 15];
        }
    }
    return out;
}

// The URL to open (password from the file when one is set) and its masked name.
Result<std::pair<std::string, std::string>> resolve(std::string_view url,
                                                    const config::NetworkSettings& settings) {
    if (Status s = check_network_input(url, settings); !s) return s.error();
    std::string open(url);
    if (!settings.password_file.empty()) {
        auto password =
            config::read_password_file(settings.password_file, "/input/network/password_file");
        if (!password) return password.error();
        const auto parts = split_url(url);
        open = parts->scheme + "://" + parts->user + ":" + percent_encode(*password) + "@" +
               parts->rest;
    }
    return std::pair{std::move(open), mask_url(url)};
}

class NetworkSource final : public Source {
  public:
    NetworkSource(std::unique_ptr<Stream> stream, double fallback_fps)
        : stream_(std::move(stream)) {
        info_.name = stream_->name();
        info_.width = stream_->decoder()->width;
        info_.height = stream_->decoder()->height;
        info_.fps = stream_->fps() > 0.0 ? stream_->fps() : fallback_fps;
        info_.live = true;
    }

    const SourceInfo& info() const override { return info_; }

    Result<std::optional<Frame>> next() override {
        auto decoded = stream_->next(corrupt_);
        if (!decoded) return decoded.error();
        if (!*decoded) return std::optional<Frame>{};
        Frame frame;
        frame.colour = std::move((*decoded)->bgr);
        cv::cvtColor(frame.colour, frame.grey, cv::COLOR_BGR2GRAY);
        frame.seq = seq_++;
        // Never backwards: the first sender report moves the times from
        // arrival to the camera's clock, which may be a little behind.
        frame.timestamp_s = std::max((*decoded)->capture_unix_s, last_timestamp_s_);
        last_timestamp_s_ = frame.timestamp_s;
        frame.camera_clock = (*decoded)->camera_clock;
        frame.ingest = Clock::now();
        return std::optional<Frame>(std::move(frame));
    }

    std::uint64_t corrupt_frames() const override { return corrupt_.load(); }

    bool set_packet_sink(PacketSink sink) override {
        stream_->set_packet_sink(std::move(sink));
        return true;
    }

  private:
    std::unique_ptr<Stream> stream_;
    SourceInfo info_;
    std::int64_t seq_ = 0;
    double last_timestamp_s_ = 0.0;
    std::atomic<std::uint64_t> corrupt_{0};
};

}  // namespace

bool is_network_input(std::string_view input) {
    const std::size_t colon = input.find("://");
    if (colon == std::string_view::npos) return false;
    const std::string scheme = lower(input.substr(0, colon));
    return scheme == "rtsp" || scheme == "rtsps" || scheme == "http" || scheme == "https";
}

std::string mask_url(std::string_view url) {
    const auto parts = split_url(url);
    if (!parts || !parts->password) return std::string(url);
    const std::size_t colon = url.find("://");
    return std::string(url.substr(0, colon)) + "://" + parts->user + ":***@" + parts->rest;
}

Status check_network_input(std::string_view url, const config::NetworkSettings& settings) {
    const auto parts = split_url(url);
    const std::string name = mask_url(url);
    if (!parts || !is_network_input(url)) {
        return usage_error(name + ": expected rtsp://, rtsps://, http:// or https://HOST/...");
    }
    for (const unsigned char c : url) {
        if (c <= ' ' || c == 0x7f) {
            return usage_error(name +
                               ": a space or control character in the URL (percent-encode it)");
        }
    }
    const std::string host = parts->rest.substr(0, parts->rest.find_first_of(":/?#"));
    if (host.empty() && !parts->rest.starts_with('[')) {
        return usage_error(name + ": no host after " + parts->scheme + "://");
    }
    if (!settings.password_file.empty()) {
        if (parts->user.empty()) {
            return usage_error(name + ": /input/network/password_file needs a user in the URL (" +
                               parts->scheme + "://USER@" + parts->rest + ")");
        }
        if (parts->password) {
            return usage_error(name +
                               ": a password in the URL and in /input/network/password_file; "
                               "keep one");
        }
    }
    return {};
}

Result<StreamProbe> probe_stream(std::string_view url, const config::NetworkSettings& settings) {
    auto target = resolve(url, settings);
    if (!target) return target.error();
    auto stream = Stream::open(target->first, target->second, settings);
    if (!stream) return stream.error();
    const Stream& s = **stream;
    StreamProbe p;
    p.url = target->second;
    p.format = s.format()->iformat->name;
    p.codec = avcodec_get_name(s.video()->codecpar->codec_id);
    if (const char* profile =
            avcodec_profile_name(s.video()->codecpar->codec_id, s.video()->codecpar->profile)) {
        p.profile = profile;
    }
    p.width = s.decoder()->width;
    p.height = s.decoder()->height;
    p.fps = s.fps();
    p.decoder = std::string(s.decoder()->codec->name) +
                (s.hardware().empty() ? " (software)" : " (" + s.hardware() + ")");
    p.wall_clock = s.format()->start_time_realtime != AV_NOPTS_VALUE;
    return p;
}

Result<std::unique_ptr<Source>> open_network_source(std::string_view url,
                                                    const config::InputSettings& settings) {
    auto target = resolve(url, settings.network);
    if (!target) return target.error();
    auto stream = Stream::open(target->first, target->second, settings.network);
    if (!stream) return stream.error();
    const Stream& s = **stream;
    spdlog::info("{}: {} {}x{} at {:.1f} fps, {} decoder{}", s.name(),
                 avcodec_get_name(s.video()->codecpar->codec_id), s.decoder()->width,
                 s.decoder()->height, s.fps(), s.decoder()->codec->name,
                 s.hardware().empty() ? " (software)" : " on " + s.hardware());
    std::unique_ptr<Source> source =
        std::make_unique<NetworkSource>(std::move(stream).value(), settings.fallback_fps);
    return source;
}

}  // namespace vvr::pipeline
