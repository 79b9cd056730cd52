// vvrd's rates: how many images a client gets, alone and beside others. These
// tests count images over seconds, so they run alone (SERIAL): a test beside
// them on two cores would change the counts, not the daemon.

#include <map>
#include <thread>

#include "vvrd_fixture.hpp"

namespace {

using namespace vvr::test::vvrd;

TEST_F(Vvrd, ASlowClientDoesNotSlowAnother) {
    const int port = start();
    auto fast = WsClient::connect(port, "/ws");
    ASSERT_TRUE(fast);
    ASSERT_TRUE(next_image(*fast));
    auto count_images = [&](std::chrono::seconds span) {
        int n = 0;
        const auto end = vvr::test::Clock::now() + span;
        while (vvr::test::Clock::now() < end) {
            auto m = fast->receive(std::chrono::duration_cast<std::chrono::milliseconds>(
                end - vvr::test::Clock::now()));
            if (m && m->binary) ++n;
        }
        return n;
    };
    const int alone = count_images(4s);
    // A client with a tiny receive buffer that never reads: its socket fills
    // after the first images and stays full.
    auto slow = WsClient::connect(port, "/ws", "vvr.v1", {}, 2048);
    ASSERT_TRUE(slow);
    std::this_thread::sleep_for(1s);
    const int with_slow = count_images(4s);
    EXPECT_GE(alone, 4) << "images in 4 s";
    EXPECT_GE(with_slow, alone * 6 / 10)
        << "alone " << alone << ", beside a slow client " << with_slow;
    const json st = json::parse(http_get(port, "/api/status").body);
    EXPECT_EQ(st["server"]["ws_clients"], 2);
}
// The wall with four sources: every source's tile arrives at the tile rate
// (2 a second here), with its newest frame, while a viewer of one of them
// gets as many images as it got alone.
TEST_F(Vvrd, WallTilesArriveAtTheirRateWhileAViewerGetsItsFullRate) {
    json config = json::parse(kConfig);
    config["stream"]["tile_hz"] = 2.0;
    config["stream"]["tile_width"] = 200;
    config["stream"]["tile_height"] = 150;
    // Four pipelines on two cores (under a sanitizer too): small scenes, a simple reference.
    config["pipeline"]["object_field"]["reference"] = "first-frame";
    config["sources"] = json::array();
    for (const char* id : {"a", "b", "c", "d"})
        config["sources"].push_back(
            {{"id", id}, {"input", "synthetic:left-box?width=192&height=144"}});
    std::ofstream(path("vvrd.json")) << config.dump();
    const int port = start();
    ASSERT_GT(port, 0);

    auto viewer = WsClient::connect(port, "/ws?source=a");
    ASSERT_TRUE(viewer);
    ASSERT_TRUE(next_image(*viewer, scaled(20s)));
    const auto span = scaled(6000ms);
    const auto count_images = [&](WsClient& ws, auto on_text) {
        int binaries = 0;
        const auto end = vvr::test::Clock::now() + span;
        while (vvr::test::Clock::now() < end) {
            auto m = ws.receive(std::chrono::duration_cast<std::chrono::milliseconds>(
                end - vvr::test::Clock::now()));
            if (!m) continue;
            if (m->binary) {
                ++binaries;
            } else {
                on_text(json::parse(m->data));
            }
        }
        return binaries;
    };
    const int alone = count_images(*viewer, [](const json&) {});

    auto wall = WsClient::connect(port, "/ws/wall");
    ASSERT_TRUE(wall);
    const auto hello = next_of_type(*wall, "wall", scaled(5s));
    ASSERT_TRUE(hello);
    EXPECT_EQ((*hello)["sources"].size(), 4u);
    EXPECT_EQ((*hello)["tile"]["hz"], 2.0);
    // Each source's first tile, then the rate.
    std::map<std::string, int> tiles;
    auto first = next_of_type(*wall, "tile", scaled(20s));
    ASSERT_TRUE(first) << "a tile";
    const auto wall_start = vvr::test::Clock::now();
    std::thread viewer_count;
    int beside = 0;
    viewer_count = std::thread([&] { beside = count_images(*viewer, [](const json&) {}); });
    std::map<std::string, json> statuses;
    int binaries = count_images(*wall, [&](const json& j) {
        if (j["type"] == "tile") {
            ++tiles[j["source"].get<std::string>()];
            EXPECT_EQ(j["width"], 200);
            EXPECT_GT(j["frame_bytes"].get<int>(), 0) << "the newest frame comes along";
        } else if (j["type"] == "status") {
            statuses[j["id"].get<std::string>()] = j;
        }
    });
    viewer_count.join();
    const double seconds =
        std::chrono::duration<double>(vvr::test::Clock::now() - wall_start).count();
    int total = 0;
    for (const char* id : {"a", "b", "c", "d"}) {
        // 2 a second, within a tile either side; fewer only by a sanitizer's slowness.
        EXPECT_GE(tiles[id], static_cast<int>(2.0 * seconds / time_scale()) - 2) << id;
        EXPECT_LE(tiles[id], static_cast<int>(2.0 * seconds) + 2) << id;
        total += tiles[id];
        ASSERT_TRUE(statuses.count(id)) << "a status of " << id << " every second";
        EXPECT_TRUE(statuses[id]["events"].is_object()) << statuses[id].dump();
    }
    EXPECT_GE(binaries, 2 * total - 2) << "each tile: its horseshoe and its newest frame";
    EXPECT_GE(beside, alone * 7 / 10)
        << "the viewer alone " << alone << ", beside the wall " << beside;
    const json st = source_status(port, "b");
    EXPECT_GT(st["tile"]["fps"].get<double>(), 0.5) << st.dump();
    EXPECT_EQ(st["watchers"], 0) << "the wall is no viewer";
    EXPECT_EQ(st["images"], 0) << "b's full image is rendered for no one";
}

}  // namespace
