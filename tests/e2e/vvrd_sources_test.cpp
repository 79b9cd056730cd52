// Several sources in one daemon: nothing of one source's rendering leaks into
// another's. Each source's image at a fixed window matches the image a
// daemon serving that source alone renders at the same window.

#include "vvrd_fixture.hpp"

namespace {

using namespace vvr::test::vvrd;

// Two scenes that differ everywhere: a rotating and a translating texture
// (20 s long, so a seek to 6 s leaves a full ring before it).
const std::vector<std::pair<std::string, std::string>> kSources = {
    {"rot", "synthetic:rotate?seconds=20"}, {"tr", "synthetic:translate?seconds=20"}};

struct Mode {
    std::string name;
    std::string message;  // the render message that sets it (and undoes the others)
};
const std::vector<Mode> kModes = {
    {"plain", R"({"type":"render","glyphs":false,"streamline_steps":0,"illustration":"none"})"},
    {"glyphs+streamlines",
     R"({"type":"render","glyphs":true,"streamline_steps":20,"illustration":"none"})"},
    {"hatching",
     R"({"type":"render","glyphs":false,"streamline_steps":0,"illustration":"hatching"})"},
};

class VvrdSources : public Vvrd {
  protected:
    // Starts a daemon serving `sources` (small images, 4 bricks of 1 s).
    std::unique_ptr<DaemonProcess> serve(
        const std::vector<std::pair<std::string, std::string>>& sources, const std::string& name,
        int* port) {
        json config = json::parse(kConfig);
        // The object field's background model is not what this test is about,
        // and four pipelines on two cores (under a sanitizer) are enough work.
        config["pipeline"]["object_field"]["reference"] = "first-frame";
        config["sources"] = json::array();
        for (const auto& [id, input] : sources)
            config["sources"].push_back({{"id", id}, {"input", input}});
        const std::string file = path(name + ".json");
        std::ofstream(file) << config.dump();
        auto d = std::make_unique<DaemonProcess>(
            VVRD_EXE, std::vector<std::string>{"--config", file, "--log-level", "debug"},
            std::vector<std::string>{}, path(name + ".log"));
        const auto url = d->wait_for_url();
        EXPECT_TRUE(url) << name << " printed no URL:\n" << d->log();
        *port = url ? DaemonProcess::port_of(*url) : 0;
        return d;
    }

    // Pauses the source, seeks to 6 s and waits for the window that ends there.
    static void pause_and_seek(WsClient& ws) {
        ASSERT_TRUE(ws.send_text(R"({"type":"playback","action":"pause"})"));
        ASSERT_TRUE(ws.send_text(R"({"type":"playback","action":"seek","position_s":6.0})"));
        json last;
        auto seeked = next_image_where(
            ws,
            [&](const json& m) {
                last = m;
                // The ring full (4 bricks of 25 frames), ending at frame 150 of the scene.
                return m["newest_frame"].get<int>() == 150 &&
                       m["frames"][1].get<int>() - m["frames"][0].get<int>() == 100;
            },
            scaled(30s));
        ASSERT_TRUE(seeked) << "no image of the window ending at 6 s; the last: " << last.dump();
    }
};

TEST_F(VvrdSources, EachSourcesImageIsTheOneItGetsAlone) {
    int shared_port = 0;
    auto shared = serve(kSources, "shared", &shared_port);
    ASSERT_NE(shared_port, 0);
    std::vector<std::unique_ptr<DaemonProcess>> alone;
    std::vector<int> alone_ports;
    for (const auto& s : kSources) {
        int port = 0;
        alone.push_back(serve({s}, "alone_" + s.first, &port));
        ASSERT_NE(port, 0);
        alone_ports.push_back(port);
    }
    // Every source is watched at once in the shared daemon, so its render
    // thread draws them in turn.
    std::vector<WsClient> in_shared;
    std::vector<WsClient> by_itself;
    for (std::size_t i = 0; i < kSources.size(); ++i) {
        auto a = WsClient::connect(shared_port, "/ws?source=" + kSources[i].first);
        auto b = WsClient::connect(alone_ports[i], "/ws?source=" + kSources[i].first);
        ASSERT_TRUE(a && b);
        in_shared.push_back(std::move(*a));
        by_itself.push_back(std::move(*b));
    }
    for (std::size_t i = 0; i < kSources.size(); ++i) {
        ASSERT_NO_FATAL_FAILURE(pause_and_seek(in_shared[i]));
        ASSERT_NO_FATAL_FAILURE(pause_and_seek(by_itself[i]));
    }
    std::vector<cv::Mat> last_shared(kSources.size());
    for (const Mode& mode : kModes) {
        for (std::size_t i = 0; i < kSources.size(); ++i) {
            ASSERT_TRUE(in_shared[i].send_text(mode.message));
            ASSERT_TRUE(by_itself[i].send_text(mode.message));
        }
        for (std::size_t i = 0; i < kSources.size(); ++i) {
            const std::string what = kSources[i].first + ", " + mode.name;
            std::optional<Image> got_first;
            std::optional<Image> want_first;
            if (mode.name == "hatching") {
                // Strokes are built off the render thread, one source's after the other's
                // in the shared daemon: wait for them before waiting for quiet. The
                // image with them may be the last one.
                auto has_strokes = [](const json& m) { return m["strokes"].get<int>() > 0; };
                got_first = next_image_where(in_shared[i], has_strokes);
                want_first = next_image_where(by_itself[i], has_strokes);
                ASSERT_TRUE(got_first && want_first) << what;
            }
            auto got = settled(in_shared[i], 2000ms, 30s, std::move(got_first));
            auto want = settled(by_itself[i], 2000ms, 30s, std::move(want_first));
            ASSERT_TRUE(got && want) << what;
            EXPECT_EQ(got->meta["frames"], want->meta["frames"]) << what;
            EXPECT_EQ(got->meta["glyphs"], want->meta["glyphs"]) << what;
            EXPECT_EQ(got->meta["lines"], want->meta["lines"]) << what;
            EXPECT_EQ(got->meta["strokes"], want->meta["strokes"]) << what;
            if (mode.name == "glyphs+streamlines") {
                EXPECT_GT(want->meta["glyphs"].get<int>(), 0) << what;
            }
            if (mode.name == "hatching") {
                EXPECT_GT(want->meta["strokes"].get<int>(), 0) << what;
            }
            const double psnr = cv::PSNR(got->pixels, want->pixels);
            EXPECT_GE(psnr, 35.0) << what;
            if (psnr < 35.0) {
                cv::imwrite(path(kSources[i].first + "_" + std::to_string(&mode - kModes.data()) +
                                 "_shared.png"),
                            got->pixels);
            }
            last_shared[i] = got->pixels;
        }
        // And the sources do differ, so matching means something.
        EXPECT_LT(cv::PSNR(last_shared[0], last_shared[1]), 30.0) << mode.name;
    }
}

}  // namespace
