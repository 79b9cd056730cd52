// FFmpeg's shared pieces for the source part (ffmpeg_stream.hpp).

#include "ffmpeg_stream.hpp"

#include <cstdio>
#include <mutex>

#include "vvr/pipeline/source/network.hpp"

namespace vvr::pipeline {

std::string ffmpeg_error(int code) {
    char text[AV_ERROR_MAX_STRING_SIZE] = {};
    av_strerror(code, text, sizeof text);
    return text;
}

namespace detail {
namespace {

// Each URL in free text (a token with "://") masked.
std::string mask_urls_in(std::string text) {
    static constexpr const char* kSeparators = " \t\"'<>";
    for (std::size_t s = text.find("://"); s != std::string::npos;) {
        const std::size_t before = text.find_last_of(kSeparators, s);
        const std::size_t begin = before == std::string::npos ? 0 : before + 1;
        const std::size_t end = std::min(text.find_first_of(kSeparators, s), text.size());
        const std::string masked = mask_url(std::string_view(text).substr(begin, end - begin));
        text.replace(begin, end - begin, masked);
        s = text.find("://", begin + masked.size());
    }
    return text;
}

// FFmpeg's messages go to our logger, at debug level (what matters reaches
// the user as our own errors), with any password in a URL masked.
void log_from_ffmpeg(void* avcl, int level, const char* format, va_list args) {
    if (level > av_log_get_level()) return;
    char line[1024];
    int print_prefix = 1;
    av_log_format_line2(avcl, level, format, args, line, sizeof line, &print_prefix);
    std::string text = line;
    while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
    text = mask_urls_in(text);
    if (!text.empty()) spdlog::debug("ffmpeg: {}", text);
}

}  // namespace

std::string lower(std::string_view s) {
    std::string out(s);
    std::transform(out.begin(), out.end(), out.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return out;
}

void init_ffmpeg() {
    static std::once_flag once;
    std::call_once(once, [] {
        avformat_network_init();
        av_log_set_level(AV_LOG_WARNING);
        av_log_set_callback(log_from_ffmpeg);
    });
}

std::string seconds_text(double s) {
    char text[32];
    std::snprintf(text, sizeof text, "%g", s);
    return text;
}

bool is_auth_error(int code) {
    return code == AVERROR_HTTP_UNAUTHORIZED || code == AVERROR_HTTP_FORBIDDEN ||
           code == AVERROR(EACCES) || code == AVERROR(EPERM);
}

}  // namespace detail
}  // namespace vvr::pipeline
