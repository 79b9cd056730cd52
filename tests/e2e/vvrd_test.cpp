// Runs vvrd as a user (or a browser, an NVR) would: a synthetic scene on a
// free loopback port, talked to over HTTP and the vvr.v1 WebSocket.

#include <map>

#include "vvrd_fixture.hpp"

namespace {

using namespace vvr::test::vvrd;

TEST_F(Vvrd, HelpAndVersion) {
    DaemonProcess version(VVRD_EXE, {"--version"}, {}, path("version.log"));
    EXPECT_EQ(version.wait_for_url(10s).value_or(""), std::string("vvrd 0.1.0"));
    EXPECT_EQ(version.wait(10s), 0);
    DaemonProcess help(VVRD_EXE, {"--help"}, {}, path("help.log"));
    EXPECT_NE(help.wait_for_url(10s).value_or("").find("vvrd"), std::string::npos);
    EXPECT_EQ(help.wait(10s), 0);
}

TEST_F(Vvrd, StreamsImagesThatDecodeToTheConfiguredSizeWithAdvancingFrames) {
    const int port = start();
    ASSERT_GT(port, 0);
    auto ws = WsClient::connect(port, "/ws?source=test");
    ASSERT_TRUE(ws);
    auto hello = next_of_type(*ws, "hello");
    ASSERT_TRUE(hello);
    EXPECT_EQ((*hello)["protocol"], "vvr.v1");
    EXPECT_EQ((*hello)["source"], "test");
    EXPECT_EQ((*hello)["sources"], json::array({"test"}));

    std::vector<Image> images;
    while (images.size() < 6) {
        auto img = next_image(*ws);
        ASSERT_TRUE(img) << "image " << images.size();
        images.push_back(std::move(*img));
    }
    for (std::size_t i = 0; i < images.size(); ++i) {
        const json& m = images[i].meta;
        ASSERT_FALSE(images[i].pixels.empty()) << "image " << i << " is not a JPEG";
        EXPECT_EQ(images[i].pixels.cols, kWidth);
        EXPECT_EQ(images[i].pixels.rows, kHeight);
        EXPECT_EQ(m["source"], "test");
        EXPECT_LE(m["capture_ms"].get<double>(), m["rendered_ms"].get<double>() + 1.0);
        EXPECT_GE(m["render_ms"].get<double>(), 0.0);
        if (i > 0) {
            const json& prev = images[i - 1].meta;
            EXPECT_GT(m["seq"].get<int>(), prev["seq"].get<int>());
            EXPECT_GE(m["frames"][1].get<int>(), prev["frames"][1].get<int>());
        }
    }
    EXPECT_GT(images.back().meta["frames"][1].get<int>(),
              images.front().meta["frames"][1].get<int>())
        << "the frame range advances";
    EXPECT_GT(images.back().meta["newest_frame"].get<int>(),
              images.front().meta["newest_frame"].get<int>());
}

TEST_F(Vvrd, ControlMessagesChangeTheNextImage) {
    const int port = start();
    auto ws = WsClient::connect(port, "/ws");  // no source: the first one
    ASSERT_TRUE(ws);
    auto first = next_image(*ws);
    ASSERT_TRUE(first);
    ASSERT_TRUE(ws->send_text(R"({"type":"view","azimuth":70,"elevation":50,"id":7})"));
    auto ack = next_of_type(*ws, "ack");
    ASSERT_TRUE(ack);
    EXPECT_EQ((*ack)["of"], "view");
    EXPECT_EQ((*ack)["id"], 7);
    auto turned = next_image_where(*ws, [](const json& m) {
        return m["view"]["azimuth"] == 70 && m["view"]["elevation"] == 50 && !m["preview"];
    });
    ASSERT_TRUE(turned);
    EXPECT_GT(mean_abs_diff(first->pixels, turned->pixels), 2.0) << "the view changed the image";

    ASSERT_TRUE(ws->send_text(
        R"({"type":"render","layout":"box","transfer_function":{"preset":"grey"},"field":"intensity"})"));
    auto box = next_image_where(*ws, [](const json& m) {
        return m["view"]["layout"] == "box" && m["view"]["transfer_function"] == "grey";
    });
    ASSERT_TRUE(box);
    EXPECT_EQ(box->meta["view"]["field"], "intensity");
    EXPECT_GT(mean_abs_diff(turned->pixels, box->pixels), 2.0);

    // A drag (a view change every 50 ms) renders previews at a lower
    // resolution, scaled to the full size; once it rests, the full image.
    std::atomic<bool> dragging{true};
    std::thread drag([&] {
        for (int i = 0; dragging && i < 400; ++i) {
            ws->send_text(R"({"type":"view","azimuth":)" + std::to_string(10 + i % 2) +
                          R"(,"interactive":true})");
            std::this_thread::sleep_for(50ms);
        }
    });
    auto preview = next_image_where(*ws, [](const json& m) { return m["preview"].get<bool>(); });
    dragging = false;
    drag.join();
    ASSERT_TRUE(preview);
    EXPECT_EQ(preview->pixels.cols, kWidth);
    ASSERT_TRUE(ws->send_text(R"({"type":"view","azimuth":10,"interactive":false})"));
    auto full = next_image_where(
        *ws, [](const json& m) { return !m["preview"].get<bool>() && m["view"]["azimuth"] == 10; });
    ASSERT_TRUE(full);
}

// Flow geometry through the protocol, and trace lines that animate while
// nothing else changes (a paused replay).
TEST_F(Vvrd, FlowGeometryShowsAndTraceLinesAnimate) {
    const int port = start({"--source", "rot=synthetic:rotate"});
    auto ws = WsClient::connect(port, "/ws?source=rot");
    ASSERT_TRUE(ws);
    ASSERT_TRUE(next_image_where(*ws, [](const json& m) { return m["frames"][1] >= 50; }));
    ASSERT_TRUE(ws->send_text(R"({"type":"playback","action":"pause"})"));
    ASSERT_TRUE(next_of_type(*ws, "ack"));
    settled(*ws, 1000ms, 1000ms);  // frames read before the pause are in
    ASSERT_TRUE(ws->send_text(R"({"type":"render","span":"none"})"));
    auto plain = next_image_where(*ws, [](const json& m) { return m["view"]["span"] == "none"; });
    ASSERT_TRUE(plain);

    ASSERT_TRUE(ws->send_text(
        R"({"type":"render","glyphs":true,"streamline_steps":15,"seeds":"first:40"})"));
    auto lines = next_image_where(
        *ws, [](const json& m) { return m["view"]["geometry"]["streamline_steps"] == 15; });
    ASSERT_TRUE(lines);
    EXPECT_EQ(lines->meta["view"]["geometry"]["seeds"], "first:40");
    EXPECT_TRUE(lines->meta["view"]["geometry"]["glyphs"].get<bool>());
    EXPECT_GT(lines->meta["glyphs"].get<int>(), 0);
    EXPECT_GT(lines->meta["lines"].get<int>(), 0);
    EXPECT_EQ(plain->meta["glyphs"], 0);
    EXPECT_GT(mean_abs_diff(plain->pixels, lines->pixels), 0.2) << "glyphs and lines show";

    ASSERT_TRUE(ws->send_text(R"({"type":"render","animate":true})"));
    auto animated = next_image_where(
        *ws, [](const json& m) { return m["view"]["geometry"]["animate"] == true; });
    ASSERT_TRUE(animated);
    // With the ring and the view unchanged, images keep coming, each with
    // the stripes moved on.
    const auto t0 = vvr::test::Clock::now();
    std::vector<Image> frames{*animated};
    while (frames.size() < 6) {
        auto img = next_image(*ws, scaled(5s));
        ASSERT_TRUE(img) << "animated image " << frames.size();
        EXPECT_EQ(img->meta["frames"], frames.front().meta["frames"]) << "the ring is as it was";
        EXPECT_GT(mean_abs_diff(frames.back().pixels, img->pixels), 0.01) << "the stripes moved";
        frames.push_back(std::move(*img));
    }
    EXPECT_LT(vvr::test::Clock::now() - t0, scaled(5s)) << "5 images at /stream/animate_hz 5";

    ASSERT_TRUE(ws->send_text(R"({"type":"render","animate":false})"));
    ASSERT_TRUE(next_image_where(
        *ws, [](const json& m) { return m["view"]["geometry"]["animate"] == false; }));
    EXPECT_FALSE(next_image(*ws, 1500ms)) << "still again once the animation stops";
}

// Hatching (SPEC §4) on a paused replay: the strokes are built off the render
// thread, and once they are ready an image shows them although neither the
// ring nor the view changed.
TEST_F(Vvrd, HatchingStrokesArriveWhenBuiltAlsoWhilePaused) {
    const int port = start();
    auto ws = WsClient::connect(port, "/ws");
    ASSERT_TRUE(ws);
    // Frames 100 to 200 hold the figure walking in (the scene's first seconds are empty).
    ASSERT_TRUE(ws->send_text(R"({"type":"playback","action":"seek","position_s":8})"));
    ASSERT_TRUE(next_image_where(*ws, [](const json& m) { return m["frames"][1] >= 200; }));
    ASSERT_TRUE(ws->send_text(R"({"type":"playback","action":"pause"})"));
    ASSERT_TRUE(next_of_type(*ws, "ack"));
    settled(*ws, 1000ms, 1000ms);  // frames read before the pause are in
    ASSERT_TRUE(ws->send_text(
        R"({"type":"render","illustration":"hatching+surface","iso":0.3,"span":"none"})"));
    auto first = next_image_where(
        *ws, [](const json& m) { return m["view"]["illustration"]["mode"] == "hatching+surface"; });
    ASSERT_TRUE(first);
    EXPECT_FLOAT_EQ(first->meta["view"]["illustration"]["iso"].get<float>(), 0.3f);
    auto hatched = next_image_where(
        *ws, [](const json& m) { return m["strokes"].get<int>() > 0; }, scaled(60s));
    ASSERT_TRUE(hatched) << "the strokes, once built";
    EXPECT_EQ(hatched->meta["frames"], first->meta["frames"]) << "the ring is as it was";
    EXPECT_GT(hatched->meta["strokes"].get<int>(), 20);
}

TEST_F(Vvrd, EveryImageMessageIsFollowedByItsJpegWhateverElseIsSent) {
    const int port = start();
    auto ws = WsClient::connect(port, "/ws");
    ASSERT_TRUE(ws);
    ASSERT_TRUE(next_image(*ws));
    // Replies (acks, errors) queue up while images stream.
    for (int i = 0; i < 40; ++i) {
        ASSERT_TRUE(ws->send_text(i % 2 ? R"({"type":"view","azimuth":)" + std::to_string(i) + "}"
                                        : std::string(R"({"type":"bogus"})")));
    }
    int images = 0;
    int replies = 0;
    bool expect_binary = false;
    const auto end = vvr::test::Clock::now() + scaled(4s);
    while (vvr::test::Clock::now() < end) {
        auto m = ws->receive(500ms);
        if (!m) continue;
        if (expect_binary) {
            ASSERT_TRUE(m->binary) << "after an image message came " << m->data.substr(0, 80);
            expect_binary = false;
            ++images;
            continue;
        }
        ASSERT_FALSE(m->binary) << "a JPEG without its image message";
        const json j = json::parse(m->data);
        if (j["type"] == "image") expect_binary = true;
        if (j["type"] == "ack" || j["type"] == "error") ++replies;
    }
    EXPECT_EQ(replies, 40) << "every message got its reply";
    EXPECT_GE(images, 3);
}

TEST_F(Vvrd, BadControlMessagesGetAnErrorNamingTheFieldAndTheStreamGoesOn) {
    const int port = start();
    auto ws = WsClient::connect(port, "/ws?source=test");
    ASSERT_TRUE(ws);
    ASSERT_TRUE(next_image(*ws));
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"not json", "/"},
        {"[1,2]", "/"},
        {R"({"azimuth":5})", "/type"},
        {R"({"type":"zoom"})", "/type"},
        {R"({"type":"view","azimuth":500})", "/azimuth"},
        {R"({"type":"view","azimuth":"left"})", "/azimuth"},
        {R"({"type":"view","zoom":2})", "/zoom"},
        {R"({"type":"render","layout":"cube"})", "/layout"},
        {R"({"type":"render","transfer_function":{"points":[{"value":0.5},{"value":0.2}]}})",
         "/transfer_function/points/1/value"},
        {R"({"type":"render","seeds":"some"})", "/seeds"},
        {R"({"type":"playback","action":"rewind"})", "/action"},
        {R"({"type":"playback","action":"seek"})", "/position_s"},
        {R"({"type":"view","id":[1]})", "/id"},
        {R"({"type":"view","pad":")" + std::string(2000, 'x') + R"("})", "/"},
    };
    for (const auto& [text, field] : cases) {
        ASSERT_TRUE(ws->send_text(text));
        auto err = next_of_type(*ws, "error");
        ASSERT_TRUE(err) << text;
        EXPECT_EQ((*err)["field"], field) << text << " -> " << err->dump();
        EXPECT_FALSE((*err)["message"].get<std::string>().empty());
    }
    // Still connected, still served.
    auto after = next_image(*ws);
    ASSERT_TRUE(after);
    EXPECT_EQ(after->pixels.cols, kWidth);
}

TEST_F(Vvrd, NothingIsRenderedForASourceNobodyWatches) {
    const int port = start();
    json before;
    for (int i = 0; i < 200; ++i) {  // until a 1 s brick has completed
        before = json::parse(http_get(port, "/api/status").body)["sources"][0];
        if (before["bricks"].get<int>() >= 1) break;
        std::this_thread::sleep_for(100ms);
    }
    ASSERT_GE(before["bricks"].get<int>(), 1);
    EXPECT_EQ(before["images"], 0) << "no watcher, no render";
    EXPECT_EQ(before["watchers"], 0);
    auto ws = WsClient::connect(port, "/ws");
    ASSERT_TRUE(ws);
    auto img = next_image(*ws);
    ASSERT_TRUE(img);
    EXPECT_GE(img->meta["frames"][1].get<int>(), 25) << "the ring kept up while unwatched";
    const json during = json::parse(http_get(port, "/api/status").body)["sources"][0];
    EXPECT_GE(during["images"].get<int>(), 1);
    EXPECT_EQ(during["watchers"], 1);
    ws.reset();
    std::this_thread::sleep_for(scaled(1500ms));  // a render under way when it left still ends
    const int images = json::parse(http_get(port, "/api/status").body)["sources"][0]["images"];
    std::this_thread::sleep_for(scaled(1500ms));
    const json after = json::parse(http_get(port, "/api/status").body)["sources"][0];
    EXPECT_EQ(after["watchers"], 0);
    EXPECT_EQ(after["images"], images) << "rendering stops when the last watcher leaves";
}

TEST_F(Vvrd, RestEndpointsAnswer) {
    const int port = start();
    // Let a few bricks through.
    auto ws = WsClient::connect(port, "/ws");
    ASSERT_TRUE(ws);
    ASSERT_TRUE(next_image_where(*ws, [](const json& m) { return m["brick"].get<int>() >= 1; }));

    const auto health = http_get(port, "/healthz");
    EXPECT_EQ(health.status, 200);
    EXPECT_EQ(health.body, "ok\n");

    const auto status = http_get(port, "/api/status");
    ASSERT_EQ(status.status, 200);
    EXPECT_EQ(status.header("content-type"), "application/json");
    const json st = json::parse(status.body);
    EXPECT_EQ(st["version"], "0.1.0");
    EXPECT_GT(st["uptime_s"].get<double>(), 0.0);
    EXPECT_FALSE(st["renderer"].get<std::string>().empty());
    ASSERT_EQ(st["sources"].size(), 1u);
    const json& s = st["sources"][0];
    EXPECT_EQ(s["id"], "test");
    EXPECT_EQ(s["state"], "streaming");
    EXPECT_GT(s["frames"].get<int>(), 25);
    EXPECT_GE(s["bricks"].get<int>(), 1);
    EXPECT_GT(s["fps_in"].get<double>(), 5.0 / time_scale());
    EXPECT_GT(s["images"].get<int>(), 0);
    EXPECT_TRUE(s["last_frame_ms"].is_number());
    EXPECT_EQ(s["playback"]["duration_s"], 40.0);

    const auto sources = http_get(port, "/api/sources");
    ASSERT_EQ(sources.status, 200);
    const json src = json::parse(sources.body);
    ASSERT_EQ(src.size(), 1u);
    EXPECT_EQ(src[0]["id"], "test");
    EXPECT_EQ(src[0]["width"], 384);

    const auto metrics = http_get(port, "/metrics");
    ASSERT_EQ(metrics.status, 200);
    EXPECT_EQ(metrics.header("content-type").rfind("text/plain; version=0.0.4", 0), 0u);
    EXPECT_NE(metrics.body.find("# TYPE vvr_frames_total counter\n"), std::string::npos);
    const std::string sample = "vvr_frames_total{source=\"test\"} ";
    const auto at = metrics.body.find(sample);
    ASSERT_NE(at, std::string::npos) << metrics.body;
    EXPECT_GT(std::atof(metrics.body.c_str() + at + sample.size()), 25.0);
    EXPECT_NE(metrics.body.find("vvr_websocket_clients 1\n"), std::string::npos) << metrics.body;

    const auto snapshot = http_get(port, "/api/snapshot.jpg?source=test");
    ASSERT_EQ(snapshot.status, 200);
    EXPECT_EQ(snapshot.header("content-type"), "image/jpeg");
    const cv::Mat snap = decode(snapshot.body);
    EXPECT_EQ(snap.cols, kWidth);
    EXPECT_EQ(snap.rows, kHeight);
    EXPECT_EQ(http_get(port, "/api/snapshot.jpg?source=nope").status, 404);

    const auto page = http_get(port, "/");
    ASSERT_EQ(page.status, 200);
    EXPECT_EQ(page.header("content-type"), "text/html; charset=utf-8");
    EXPECT_NE(page.header("content-security-policy").find("script-src 'self'"), std::string::npos);
    EXPECT_NE(page.body.find("app.js"), std::string::npos);
    EXPECT_EQ(http_get(port, "/app.js").header("content-type"), "text/javascript; charset=utf-8");
    EXPECT_EQ(http_get(port, "/style.css").header("content-type"), "text/css; charset=utf-8");
    EXPECT_EQ(http_get(port, "/no-such-page").status, 404);
}

// The mask tuner: the newest frame with its object-field masks over it. A
// texture that moves everywhere is all foreground, so the frame is tinted
// the moving field's orange.
TEST_F(Vvrd, TheMaskViewShowsTheNewestFramesMasks) {
    const int port = start({"--source", "walk=synthetic:translate?vx=2&seconds=20"});
    auto ws = WsClient::connect(port, "/ws?source=walk");
    ASSERT_TRUE(ws);
    ASSERT_TRUE(next_image_where(
        *ws, [](const json& m) { return m["brick"].get<int>() >= 2; }, scaled(30s)));
    const auto masks = http_get(port, "/api/masks.jpg?source=walk");
    ASSERT_EQ(masks.status, 200) << masks.body;
    EXPECT_EQ(masks.header("content-type"), "image/jpeg");
    EXPECT_EQ(masks.header("cache-control"), "no-store");
    const cv::Mat image = decode(masks.body);
    ASSERT_EQ(image.size(), cv::Size(384, 288));  // the working size
    std::vector<cv::Mat> bgr;
    cv::split(image, bgr);
    // Where the texture is flat it does not change as it moves: not all of it is foreground.
    cv::Mat orange = bgr[2] > bgr[0] + 60;
    EXPECT_GT(cv::countNonZero(orange), image.total() / 4);
    EXPECT_EQ(http_get(port, "/api/masks.jpg?source=nope").status, 404);
}

// A source's events reach its WebSocket clients as they open and close, and
// the same events are in the store behind /api/events, with thumbnails.
TEST_F(Vvrd, EventsReachTheWebSocketTheStoreAndTheHorseshoe) {
    // A ring of 12 s: the entry's frame stays in the window shown while its
    // event is detected, stored and read here, also when a sanitizer slows
    // detection down.
    json config = json::parse(kConfig);
    config["render"]["bricks"] = 12;
    std::ofstream(path("vvrd.json")) << config.dump();
    const int port = start({"--source", "fall=synthetic:fall"});
    auto ws = WsClient::connect(port, "/ws?source=fall");
    ASSERT_TRUE(ws);
    // Every image's markers as they come, by event id (with the image's
    // frames and size): the marker shows while its frame is in the window,
    // which may be before the event message is read.
    std::map<std::string, std::pair<json, json>> markers;
    const auto read = [&](std::chrono::milliseconds timeout) -> std::optional<json> {
        auto m = ws->receive(timeout);
        if (!m || m->binary) return m ? std::optional<json>(json::object()) : std::nullopt;
        json j = json::parse(m->data);
        if (j["type"] == "image") {
            EXPECT_TRUE(j["markers"].is_array()) << j.dump();
            for (const auto& mk : j["markers"]) {
                markers.emplace(mk["id"].get<std::string>(),
                                std::pair{mk, json{{"frames", j["frames"]},
                                                   {"width", j["width"]},
                                                   {"height", j["height"]}}});
            }
        }
        return j;
    };
    // The figure comes in from the left after 2.1 s and is tracked 0.6 s later.
    std::optional<json> entered;
    const auto deadline = vvr::test::Clock::now() + scaled(30s);
    while (!entered && vvr::test::Clock::now() < deadline) {
        auto m = read(scaled(30s));
        ASSERT_TRUE(m) << "no message";
        if ((*m)["type"] != "event") continue;
        EXPECT_TRUE((*m)["phase"] == "opened" || (*m)["phase"] == "updated" ||
                    (*m)["phase"] == "closed")
            << m->dump();
        if ((*m)["event"]["type"] == "entered") entered = m;
    }
    ASSERT_TRUE(entered);
    const json& e = (*entered)["event"];
    EXPECT_EQ(e["source"], "fall");
    EXPECT_NEAR(e["start_s"].get<double>(), 2.12, 1.0);
    EXPECT_EQ(e["bbox"].size(), 4u);

    const std::string id = e["id"].get<std::string>();
    std::optional<json> stored;
    for (const auto until = vvr::test::Clock::now() + scaled(10s);
         !stored && vvr::test::Clock::now() < until; std::this_thread::sleep_for(100ms)) {
        const auto page = http_get(port, "/api/events?source=fall&type=entered");
        ASSERT_EQ(page.status, 200) << page.body;
        const json got = json::parse(page.body);
        for (const auto& s : got["events"]) {
            if (s["id"] == id) stored = s;
        }
    }
    ASSERT_TRUE(stored) << "event " << id << " not in the store";
    const auto thumbnail = http_get(port, "/api/events/" + id + "/thumbnail.jpg");
    ASSERT_EQ(thumbnail.status, 200);
    EXPECT_FALSE(decode(thumbnail.body).empty());

    // Its marker on the horseshoe: in the images' metadata while its frame is shown.
    for (const auto until = vvr::test::Clock::now() + scaled(20s);
         !markers.count(id) && vvr::test::Clock::now() < until;) {
        ASSERT_TRUE(read(scaled(20s))) << "no message";
    }
    ASSERT_TRUE(markers.count(id)) << "no image marked " << id;
    const auto& [marker, image] = markers.at(id);
    const auto frames = image["frames"];
    EXPECT_GE(marker["frame"].get<std::int64_t>(), frames[0].get<std::int64_t>());
    EXPECT_LT(marker["frame"].get<std::int64_t>(), frames[1].get<std::int64_t>());
    EXPECT_GE(marker["x"].get<double>(), 0.0);
    EXPECT_LT(marker["x"].get<double>(), image["width"].get<double>());
    EXPECT_GE(marker["y"].get<double>(), 0.0);
    EXPECT_LT(marker["y"].get<double>(), image["height"].get<double>());
    EXPECT_EQ(marker["type"], "entered");
    EXPECT_EQ(marker["frame"], e["first_frame"]);
}

TEST_F(Vvrd, MjpegStreamDeliversJpegParts) {
    const int port = start();
    auto s = vvr::test::Socket::connect(port);
    ASSERT_TRUE(s);
    ASSERT_TRUE(s->send_all("GET /stream.mjpg?source=test HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"));
    const auto deadline = vvr::test::Clock::now() + 30s;
    auto head = s->read_until("\r\n\r\n", deadline);
    ASSERT_TRUE(head);
    const auto response = vvr::test::parse_head(*head);
    EXPECT_EQ(response.status, 200);
    EXPECT_EQ(response.header("content-type"), "multipart/x-mixed-replace; boundary=vvrframe");
    for (int part = 0; part < 3; ++part) {
        auto boundary = s->read_until("--vvrframe\r\n", deadline);
        ASSERT_TRUE(boundary) << "part " << part;
        auto part_head = s->read_until("\r\n\r\n", deadline);
        ASSERT_TRUE(part_head);
        const auto h = vvr::test::parse_head("HTTP/1.1 200 OK\r\n" + *part_head);
        EXPECT_EQ(h.header("content-type"), "image/jpeg");
        auto body = s->read_exact(std::stoul(h.header("content-length")), deadline);
        ASSERT_TRUE(body);
        const cv::Mat img = decode(*body);
        EXPECT_EQ(img.cols, kWidth) << "part " << part;
        EXPECT_EQ(img.rows, kHeight);
    }
}

TEST_F(Vvrd, PathsOutsideTheWebRootAreRefused) {
    const int port = start();
    for (const std::string target :
         {"/../CMakeLists.txt", "/..%2fCMakeLists.txt", "/%2e%2e/%2e%2e/etc/passwd",
          "/web/../../README.md", "//etc/passwd", "/..\\README.md", "/%2e%2e%5cREADME.md"}) {
        const auto r = http_get(port, target);
        EXPECT_NE(r.status, 200) << target;
        EXPECT_GE(r.status, 400) << target;
        EXPECT_EQ(r.body.find("cmake_minimum_required"), std::string::npos) << target;
        EXPECT_EQ(r.body.find("root:"), std::string::npos) << target;
    }
    EXPECT_EQ(http_get(port, "/healthz").status, 200) << "and it still serves";
}

TEST_F(Vvrd, AWebDirServesItsFilesAndNothingOutsideIt) {
    fs::create_directories(path("web"));
    std::ofstream(path("web/index.html")) << "<!doctype html><title>custom</title>";
    std::ofstream(path("secret.txt")) << "outside the web root";
    fs::create_symlink(path("secret.txt"), path("web/link.txt"));
    const int port = start({"--web-dir", path("web")});
    const auto page = http_get(port, "/");
    EXPECT_EQ(page.status, 200);
    EXPECT_EQ(page.body, "<!doctype html><title>custom</title>");
    EXPECT_EQ(page.header("content-type"), "text/html; charset=utf-8");
    const auto link = http_get(port, "/link.txt");
    EXPECT_EQ(link.status, 404) << "a link out of the folder is not followed";
    EXPECT_EQ(link.body.find("outside"), std::string::npos);
    EXPECT_EQ(http_get(port, "/app.js").status, 404) << "the built-in copy is not mixed in";
    EXPECT_EQ(http_get(port, "/api/status").status, 200);
}

TEST_F(Vvrd, WithATokenEveryRequestNeedsIt) {
    const int port = start({}, {"VVR_TOKEN=s3cret-token"});
    ASSERT_GT(port, 0);
    for (const std::string target : {"/", "/healthz", "/api/status", "/metrics", "/app.js",
                                     "/api/snapshot.jpg", "/api/masks.jpg", "/stream.mjpg"}) {
        const auto r = http_get(port, target);
        EXPECT_EQ(r.status, 401) << target;
        EXPECT_NE(r.header("www-authenticate").find("Bearer"), std::string::npos) << target;
    }
    EXPECT_EQ(http_get(port, "/healthz", {"Authorization: Bearer wrong"}).status, 401);
    EXPECT_EQ(http_get(port, "/healthz", {"Authorization: Bearer s3cret-toke"}).status, 401);
    EXPECT_EQ(http_get(port, "/healthz", {"Authorization: Bearer s3cret-token"}).status, 200);
    EXPECT_EQ(http_get(port, "/healthz?token=s3cret-token").status, 200);
    EXPECT_EQ(http_get(port, "/healthz", {"Cookie: a=b; vvr_token=s3cret-token"}).status, 200);
    // The page opened with ?token= leaves a cookie for its own requests.
    const auto page = http_get(port, "/?token=s3cret-token");
    EXPECT_EQ(page.status, 200);
    EXPECT_NE(page.header("set-cookie").find("vvr_token=s3cret-token"), std::string::npos);
    EXPECT_NE(page.header("set-cookie").find("HttpOnly"), std::string::npos);

    int code = 0;
    EXPECT_FALSE(WsClient::connect(port, "/ws", "vvr.v1", {}, 0, &code));
    EXPECT_NE(code, 101);
    EXPECT_FALSE(WsClient::connect(port, "/ws?token=nope", "vvr.v1", {}, 0, &code));
    auto ws = WsClient::connect(port, "/ws?token=s3cret-token");
    ASSERT_TRUE(ws);
    EXPECT_TRUE(next_of_type(*ws, "hello"));
    auto ws2 = WsClient::connect(port, "/ws", "vvr.v1", {"Authorization: Bearer s3cret-token"});
    ASSERT_TRUE(ws2);
    EXPECT_TRUE(next_of_type(*ws2, "hello"));
}

TEST_F(Vvrd, WebSocketsNeedTheProtocolAndAKnownSource) {
    const int port = start();
    int code = 0;
    EXPECT_FALSE(WsClient::connect(port, "/ws", "", {}, 0, &code)) << "no subprotocol";
    EXPECT_FALSE(WsClient::connect(port, "/ws", "chat", {}, 0, &code)) << "another subprotocol";
    EXPECT_FALSE(WsClient::connect(port, "/elsewhere", "vvr.v1", {}, 0, &code)) << "another path";
    auto ws = WsClient::connect(port, "/ws?source=nope");
    ASSERT_TRUE(ws);
    auto err = next_of_type(*ws, "error");
    ASSERT_TRUE(err);
    EXPECT_EQ((*err)["field"], "/source");
    EXPECT_NE((*err)["message"].get<std::string>().find("test"), std::string::npos)
        << "names the sources there are";
    EXPECT_FALSE(ws->receive(5s)) << "then the server closes";
    EXPECT_TRUE(ws->closed());
}

TEST_F(Vvrd, ClientsBeyondTheLimitAreRefused) {
    std::ofstream(path("vvrd.json")) << R"({"server": {"port": 0, "max_clients": 2}})";
    const int port = start();
    auto a = WsClient::connect(port, "/ws");
    auto b = WsClient::connect(port, "/ws");
    ASSERT_TRUE(a && b);
    ASSERT_TRUE(next_of_type(*a, "hello"));
    ASSERT_TRUE(next_of_type(*b, "hello"));
    int code = 0;
    EXPECT_FALSE(WsClient::connect(port, "/ws", "vvr.v1", {}, 0, &code)) << "a third WebSocket";
    EXPECT_EQ(http_get(port, "/stream.mjpg").status, 503) << "or an MJPEG client";
    EXPECT_EQ(http_get(port, "/healthz").status, 200) << "plain requests are not clients";
    a.reset();
    std::this_thread::sleep_for(300ms);
    auto c = WsClient::connect(port, "/ws");
    ASSERT_TRUE(c) << "a place came free";
    EXPECT_TRUE(next_of_type(*c, "hello"));
}

TEST_F(Vvrd, SigtermStopsCleanlyWithinTwoSeconds) {
    const int port = start();
    auto ws = WsClient::connect(port, "/ws");
    ASSERT_TRUE(ws);
    ASSERT_TRUE(next_image(*ws));
    auto mjpeg = vvr::test::Socket::connect(port);
    ASSERT_TRUE(mjpeg);
    ASSERT_TRUE(mjpeg->send_all("GET /stream.mjpg HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"));
    std::chrono::milliseconds took{};
    const auto limit = scaled(2000ms);
    const auto rc = daemon_->stop(SIGTERM, limit, &took);
    ASSERT_TRUE(rc) << "still running " << limit.count() << " ms after SIGTERM";
    EXPECT_EQ(*rc, 0);
    EXPECT_LT(took.count(), limit.count());
    EXPECT_NE(daemon_->log().find("stopped in"), std::string::npos);
    // What was on the way still arrives; then the close.
    const auto deadline = vvr::test::Clock::now() + scaled(3s);
    while (!ws->closed() && vvr::test::Clock::now() < deadline) ws->receive(500ms);
    EXPECT_TRUE(ws->closed()) << "the WebSocket was closed";
}

TEST_F(Vvrd, PlaybackPausesSeeksAndResumes) {
    const int port = start();
    auto ws = WsClient::connect(port, "/ws");
    ASSERT_TRUE(ws);
    ASSERT_TRUE(next_image(*ws));
    ASSERT_TRUE(ws->send_text(R"({"type":"playback","action":"pause"})"));
    auto ack = next_of_type(*ws, "ack");
    ASSERT_TRUE(ack);
    EXPECT_EQ((*ack)["of"], "playback");
    EXPECT_TRUE((*ack)["status"]["playback"]["paused"].get<bool>());
    std::this_thread::sleep_for(500ms);
    const auto frames = [&] {
        return json::parse(http_get(port, "/api/status").body)["sources"][0]["frames"].get<int>();
    };
    const int paused_at = frames();
    std::this_thread::sleep_for(1s);
    EXPECT_EQ(frames(), paused_at) << "no frames are read while paused";
    EXPECT_EQ(json::parse(http_get(port, "/api/status").body)["sources"][0]["state"], "paused");

    // Seek while paused: the ring refills with the window that ends there.
    ASSERT_TRUE(ws->send_text(R"({"type":"playback","action":"seek","position_s":20})"));
    ASSERT_TRUE(next_of_type(*ws, "ack"));
    std::string seen;  // every image's media time, for the message
    auto seeked = next_image_where(*ws, [&seen](const json& m) {
        const double t = m["media_time_s"].get<double>();
        seen += " " + std::to_string(t);
        return t > 19.0 && t < 20.5;
    });
    ASSERT_TRUE(seeked) << "an image of the window ending at 20 s; images at media times:" << seen
                        << "; status "
                        << json::parse(http_get(port, "/api/status").body)["sources"][0].dump();
    std::this_thread::sleep_for(500ms);
    const json st = json::parse(http_get(port, "/api/status").body)["sources"][0];
    EXPECT_GE(st["playback"]["position_s"].get<double>(), 19.0);
    EXPECT_LE(st["playback"]["position_s"].get<double>(), 20.05);

    ASSERT_TRUE(ws->send_text(R"({"type":"playback","action":"speed","speed":2})"));
    ASSERT_TRUE(ws->send_text(R"({"type":"playback","action":"resume"})"));
    auto moving =
        next_image_where(*ws, [](const json& m) { return m["media_time_s"].get<double>() > 21.0; });
    ASSERT_TRUE(moving) << "plays on after resume";
    const json after = json::parse(http_get(port, "/api/status").body)["sources"][0];
    EXPECT_EQ(after["playback"]["speed"], 2.0);
    EXPECT_EQ(after["state"], "streaming");
}

TEST_F(Vvrd, RecordedFilesReplayAndSeek) {
    // A 4 s clip: a bar that moves one pixel a frame, so every frame differs.
    const std::string clip = path("clip.mkv");
    {
        cv::VideoWriter writer(clip, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), 25, {160, 120});
        ASSERT_TRUE(writer.isOpened());
        for (int i = 0; i < 100; ++i) {
            cv::Mat frame(120, 160, CV_8UC3, cv::Scalar(30, 30, 30));
            cv::rectangle(frame, cv::Rect(10 + i, 40, 12, 40), cv::Scalar(220, 220, 220),
                          cv::FILLED);
            writer.write(frame);
        }
    }
    const int port = start({"--source", "clip=" + clip});
    const json sources = json::parse(http_get(port, "/api/sources").body);
    ASSERT_EQ(sources.size(), 1u);
    EXPECT_EQ(sources[0]["id"], "clip");
    EXPECT_TRUE(sources[0]["seekable"].get<bool>());
    EXPECT_DOUBLE_EQ(sources[0]["duration_s"].get<double>(), 4.0);
    auto ws = WsClient::connect(port, "/ws?source=clip");
    ASSERT_TRUE(ws);
    ASSERT_TRUE(next_image(*ws));
    ASSERT_TRUE(ws->send_text(R"({"type":"playback","action":"pause"})"));
    ASSERT_TRUE(ws->send_text(R"({"type":"playback","action":"seek","position_s":3.0})"));
    std::vector<double> times;  // of every image seen, for the message
    auto seeked = next_image_where(*ws, [&times](const json& m) {
        const double t = m["media_time_s"].get<double>();
        times.push_back(t);
        // The newest frame at the seek target (frame 75, 3.0 s) or just before it.
        return t > 2.7 && t <= 3.0 + 1e-6;
    });
    std::string seen;
    for (const double t : times) seen += " " + std::to_string(t);
    ASSERT_TRUE(seeked) << "the window ending at 3 s; images at media times:" << seen;
    EXPECT_EQ(seeked->pixels.cols, kWidth);
}

// A camera (the fake V4L2 driver, preloaded into vvrd) streams; unplugged,
// it shows as reconnecting with the reason, and streams again once it is back.
TEST_F(Vvrd, ACameraStreamsAndComesBackAfterUnplug) {
    const int port =
        start({"--source", "cam=v4l2:/dev/video-fake0"},
              fake_camera_env("width=320;height=240;fps=25;unplug_after=75;replug_after_ms=1500"));
    ASSERT_GT(port, 0);
    auto ws = WsClient::connect(port, "/ws?source=cam");
    ASSERT_TRUE(ws);
    auto first = next_image(*ws);
    ASSERT_TRUE(first) << "images from the camera";
    EXPECT_EQ(first->pixels.cols, kWidth);
    const auto wait_for = [&](const std::string& want, std::chrono::milliseconds limit) {
        return wait_for_status(port, "cam", limit,
                               [&](const json& s) { return s["state"] == want; });
    };
    const json lost = wait_for("reconnecting", scaled(8s));
    ASSERT_EQ(lost["state"], "reconnecting") << lost.dump();
    // The loss, or a retry that found no device since: the reason names the camera and what
    // became of it.
    const std::string reason = lost["reason"].get<std::string>();
    EXPECT_TRUE(reason.starts_with("v4l2:/dev/video-fake0: device lost") ||
                reason.starts_with("v4l2:/dev/video-fake0: no such device"))
        << lost.dump();
    const json back = wait_for("streaming", scaled(15s));
    ASSERT_EQ(back["state"], "streaming") << back.dump();
    const std::int64_t since = first->meta["newest_frame"].get<std::int64_t>();
    EXPECT_TRUE(next_image_where(*ws, [&](const json& m) {
        return m["newest_frame"].get<std::int64_t>() != since;
    })) << "images again after the camera came back";
}

// A camera that stops sending is "no-signal", not frozen: reopened with backoff.
TEST_F(Vvrd, ASilentCameraIsNoSignal) {
    std::ofstream(path("silent.json")) << camera_config(0.5);
    daemon_ = std::make_unique<DaemonProcess>(
        VVRD_EXE, std::vector<std::string>{"--config", path("silent.json")},
        fake_camera_env("width=320;height=240;fps=25;formats=MJPG;corrupt_at=3;stall_after=10"),
        path("vvrd.log"));
    const auto url = daemon_->wait_for_url();
    ASSERT_TRUE(url);
    const int port = DaemonProcess::port_of(*url);
    const json st = wait_for_status(port, "cam", scaled(10s),
                                    [](const json& s) { return s["state"] == "no-signal"; });
    ASSERT_EQ(st["state"], "no-signal") << st.dump();
    EXPECT_EQ(st["reason"], "v4l2:/dev/video-fake0: no frame for 0.5 s (no signal)");
    const std::string metrics = http_get(port, "/metrics").body;
    EXPECT_NE(metrics.find("vvr_source_up{source=\"cam\"} 0\n"), std::string::npos);
    // The corrupt MJPEG frame before the silence was skipped and counted
    // (once per opening: the fake delivers it again after each reopen).
    EXPECT_GE(st["corrupt"].get<int>(), 1) << st.dump();
    EXPECT_EQ(metrics.find("vvr_frames_corrupt_total{source=\"cam\"} 0\n"), std::string::npos)
        << metrics;
    EXPECT_NE(metrics.find("vvr_frames_corrupt_total{source=\"cam\"} "), std::string::npos);
}

TEST_F(Vvrd, ASourceThatCannotOpenIsRetriedAndReported) {
    const int port =
        start({"--source", "cam=v4l2:/dev/video-none", "--source", "synthetic:left-box"});
    ASSERT_GT(port, 0) << "one missing camera does not stop the daemon";
    std::this_thread::sleep_for(1500ms);
    const json st = json::parse(http_get(port, "/api/status").body);
    ASSERT_EQ(st["sources"].size(), 2u);
    EXPECT_EQ(st["sources"][0]["id"], "cam");
    EXPECT_EQ(st["sources"][0]["state"], "reconnecting");
    EXPECT_NE(st["sources"][0]["reason"].get<std::string>().find("/dev/video-none"),
              std::string::npos);
    EXPECT_EQ(st["sources"][1]["id"], "left-box");
    EXPECT_EQ(st["sources"][1]["state"], "streaming");
    const std::string metrics = http_get(port, "/metrics").body;
    EXPECT_NE(metrics.find("vvr_source_up{source=\"cam\"} 0\n"), std::string::npos);
    EXPECT_NE(metrics.find("vvr_source_up{source=\"left-box\"} 1\n"), std::string::npos);
    auto ws = WsClient::connect(port, "/ws?source=cam");
    ASSERT_TRUE(ws);
    auto hello = next_of_type(*ws, "hello");
    ASSERT_TRUE(hello);
    EXPECT_EQ((*hello)["status"]["state"], "reconnecting");
    EXPECT_FALSE(next_image(*ws, 1500ms)) << "no images from a source without frames";
    auto paused = ws->send_text(R"({"type":"playback","action":"pause"})");
    ASSERT_TRUE(paused);
    auto err = next_of_type(*ws, "error");
    ASSERT_TRUE(err);
    EXPECT_EQ((*err)["field"], "/action") << "a camera cannot pause";
}

std::string shell(const std::string& command) {
    std::string out;
    FILE* pipe = popen(command.c_str(), "r");
    if (!pipe) return out;
    char buf[4096];
    while (std::size_t n = std::fread(buf, 1, sizeof buf, pipe)) out.append(buf, n);
    pclose(pipe);
    return out;
}

TEST_F(Vvrd, ServesHttpsWhenACertificateIsConfigured) {
    shell("openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost -keyout " +
          path("key.pem") + " -out " + path("cert.pem") + " 2>&1");
    ASSERT_TRUE(fs::exists(path("cert.pem")));
    std::ofstream(path("tls.json")) << R"({"server": {"port": 0, "tls_cert": ")" +
                                           path("cert.pem") + R"(", "tls_key": ")" +
                                           path("key.pem") + R"(", "token": "tls-token-1"}})";
    daemon_ = std::make_unique<DaemonProcess>(
        VVRD_EXE, std::vector<std::string>{"--config", path("tls.json")},
        std::vector<std::string>{}, path("vvrd.log"));
    const auto url = daemon_->wait_for_url();
    ASSERT_TRUE(url);
    EXPECT_EQ(url->rfind("https://127.0.0.1:", 0), 0u) << *url;
    const int port = DaemonProcess::port_of(*url);
    const std::string reply = shell(
        "printf 'GET /healthz?token=tls-token-1 HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: "
        "close\r\n\r\n' | timeout 10 openssl s_client -quiet -connect 127.0.0.1:" +
        std::to_string(port) + " 2>/dev/null");
    EXPECT_EQ(reply.rfind("HTTP/1.1 200", 0), 0u) << reply;
    EXPECT_NE(reply.find("\r\n\r\nok\n"), std::string::npos) << reply;
    // The viewer's page gets the token as a cookie, which under TLS is Secure.
    const std::string page = shell(
        "printf 'GET /?token=tls-token-1 HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: "
        "close\r\n\r\n' | timeout 10 openssl s_client -quiet -connect 127.0.0.1:" +
        std::to_string(port) + " 2>/dev/null");
    EXPECT_NE(
        page.find("set-cookie: vvr_token=tls-token-1; Path=/; HttpOnly; SameSite=Strict; Secure"),
        std::string::npos)
        << page.substr(0, 2000);
    EXPECT_EQ(http_get(port, "/healthz", {}, 3s).status, 0) << "no plain HTTP on a TLS port";

    std::ofstream(path("missing.json"))
        << R"({"server": {"port": 0, "tls_cert": "/nonexistent/cert.pem", "tls_key": "/nonexistent/key.pem"}})";
    DaemonProcess missing(VVRD_EXE, {"--config", path("missing.json")}, {}, path("missing.log"));
    EXPECT_EQ(missing.wait(20s), 1);
    EXPECT_NE(missing.log().find("tls_cert"), std::string::npos) << missing.log();
}

TEST_F(Vvrd, ConfigErrorsRefuseToStartAndNameTheKey) {
    std::ofstream(path("bad.json")) << R"({"server": {"port": 70000, "colour": 1}})";
    DaemonProcess bad(VVRD_EXE, {"--config", path("bad.json")}, {}, path("bad.log"));
    EXPECT_EQ(bad.wait(10s), 2);
    EXPECT_NE(bad.log().find("/server/port"), std::string::npos) << bad.log();
    EXPECT_NE(bad.log().find("/server/colour"), std::string::npos) << bad.log();

    DaemonProcess open(VVRD_EXE, {"--listen", "0.0.0.0", "--port", "0"}, {}, path("open.log"));
    EXPECT_EQ(open.wait(10s), 2);
    EXPECT_NE(open.log().find("/server/listen"), std::string::npos) << open.log();

    DaemonProcess scene(VVRD_EXE, {"--port", "0", "--source", "synthetic:no-such-scene"}, {},
                        path("scene.log"));
    EXPECT_EQ(scene.wait(10s), 2);
    EXPECT_NE(scene.log().find("/sources/0/input"), std::string::npos) << scene.log();

    const int port = start();
    DaemonProcess busy(VVRD_EXE, {"--port", std::to_string(port)}, {}, path("busy.log"));
    EXPECT_EQ(busy.wait(20s), 1);
    EXPECT_NE(busy.log().find("cannot listen"), std::string::npos) << busy.log();
}

}  // namespace
