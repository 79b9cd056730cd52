// The server's request rules: token comparison, paths, content types, and the
// rate meter behind fps figures.

#include <gtest/gtest.h>

#include "vvr/server/http_server.hpp"
#include "vvr/server/rate_meter.hpp"

namespace {

using namespace vvr::server;

TEST(Token, MatchesOnlyTheWholeToken) {
    EXPECT_TRUE(token_matches("s3cret", "s3cret"));
    EXPECT_FALSE(token_matches("s3cre", "s3cret"));
    EXPECT_FALSE(token_matches("s3crett", "s3cret"));
    EXPECT_FALSE(token_matches("S3cret", "s3cret"));
    EXPECT_FALSE(token_matches("", "s3cret"));
    EXPECT_FALSE(token_matches("", "")) << "no configured token matches nothing";
    // A prefix repeated to the token's length is still wrong.
    EXPECT_FALSE(token_matches("abab", "abac"));
}

TEST(Paths, UnsafeOnesAreRecognised) {
    EXPECT_FALSE(unsafe_path("/"));
    EXPECT_FALSE(unsafe_path("/app.js"));
    EXPECT_FALSE(unsafe_path("/api/status"));
    EXPECT_TRUE(unsafe_path(""));
    EXPECT_TRUE(unsafe_path("app.js"));
    EXPECT_TRUE(unsafe_path("/../etc/passwd"));
    EXPECT_TRUE(unsafe_path("/a/../../b"));
    EXPECT_TRUE(unsafe_path("/..\\b"));
    EXPECT_TRUE(unsafe_path("//etc/passwd"));
    EXPECT_TRUE(unsafe_path(std::string_view("/a\0b", 4)));
    EXPECT_TRUE(unsafe_path("/a\nb"));
}

TEST(Mime, ByExtension) {
    EXPECT_EQ(mime_type("index.html"), "text/html; charset=utf-8");
    EXPECT_EQ(mime_type("app.js"), "text/javascript; charset=utf-8");
    EXPECT_EQ(mime_type("style.css"), "text/css; charset=utf-8");
    EXPECT_EQ(mime_type("favicon.svg"), "image/svg+xml");
    EXPECT_EQ(mime_type("data.bin"), "application/octet-stream");
}

TEST(RateMeter, EventsPerSecondOverTheWindow) {
    using namespace std::chrono_literals;
    RateMeter meter(3s);
    const auto t0 = RateMeter::Clock::time_point{} + 100s;
    EXPECT_EQ(meter.rate(t0), 0.0);
    for (int i = 0; i <= 20; ++i) meter.add(t0 + i * 100ms);  // 10 per second for 2 s
    EXPECT_NEAR(meter.rate(t0 + 2s), 10.0, 1e-9);
    meter.add(t0 + 2s + 500ms, 5.0);  // a batch of 5 counts as 5
    EXPECT_NEAR(meter.rate(t0 + 2500ms), 25.0 / 2.5, 1e-9);
    // A stream that stops decays rather than holding its last rate...
    EXPECT_LT(meter.rate(t0 + 3500ms), 25.0 / 2.5 * 0.8);
    // ...and old events leave the window.
    EXPECT_EQ(meter.rate(t0 + 10s), 0.0);
}

}  // namespace
