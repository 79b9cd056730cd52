// vvrd on a LAN: who may connect (Host, Origin), what a token's role allows,
// and the limits a client cannot push past (control rate, keepalive, client
// count, snapshot deadline).

#include "vvrd_fixture.hpp"

namespace {

using namespace vvr::test::vvrd;

json server_counters(int port) {
    const auto r = http_get(port, "/api/status", {"Authorization: Bearer op-secret-1"});
    return json::parse(r.body, nullptr, false)["server"];
}

TEST_F(Vvrd, WebSocketsFromAnotherSitesPageAreForbidden) {
    std::ofstream(path("vvrd.json")) << R"({
      "server": {"port": 0, "allowed_origins": ["https://nvr.example.org"]},
      "pipeline": {"brick_seconds": 1.0}, "render": {"width": 160, "height": 120}})";
    const int port = start();
    int code = 0;
    EXPECT_FALSE(
        WsClient::connect(port, "/ws", "vvr.v1", {"Origin: http://evil.example"}, 0, &code));
    EXPECT_EQ(code, 403) << "a page on another site";
    EXPECT_FALSE(WsClient::connect(port, "/ws", "vvr.v1", {"Origin: null"}, 0, &code));
    EXPECT_EQ(code, 403) << "a sandboxed page";
    const std::string own = "Origin: http://127.0.0.1:" + std::to_string(port);
    auto mine = WsClient::connect(port, "/ws", "vvr.v1", {own});
    ASSERT_TRUE(mine) << "the daemon's own page";
    EXPECT_TRUE(next_of_type(*mine, "hello"));
    auto listed = WsClient::connect(port, "/ws", "vvr.v1", {"Origin: https://nvr.example.org"});
    EXPECT_TRUE(listed) << "an origin in /server/allowed_origins";
    auto tool = WsClient::connect(port, "/ws");
    EXPECT_TRUE(tool) << "a client that is not a browser sends no Origin";
    const json status = json::parse(http_get(port, "/api/status").body);
    EXPECT_EQ(status["server"]["rejected_origin"], 2) << status.dump();
}

// DNS rebinding: a name the attacker controls, pointed at this machine.
TEST_F(Vvrd, RequestsForHostNamesItDoesNotAnswerToAreMisdirected) {
    std::ofstream(path("vvrd.json")) << R"({
      "server": {"port": 0, "allowed_hosts": ["nvr.example.org"]},
      "pipeline": {"brick_seconds": 1.0}, "render": {"width": 160, "height": 120}})";
    const int port = start();
    const auto evil = http_get(port, "/api/status", {"Host: evil.example:" + std::to_string(port)});
    EXPECT_EQ(evil.status, 421);
    EXPECT_NE(evil.body.find("/server/allowed_hosts"), std::string::npos) << evil.body;
    EXPECT_EQ(http_get(port, "/", {"Host: evil.example"}).status, 421) << "the viewer too";
    int code = 0;
    EXPECT_FALSE(WsClient::connect(port, "/ws", "vvr.v1", {"Host: evil.example"}, 0, &code));
    EXPECT_EQ(code, 421) << "a WebSocket too";
    EXPECT_EQ(http_get(port, "/api/status", {"Host: nvr.example.org"}).status, 200);
    EXPECT_EQ(http_get(port, "/api/status", {"Host: localhost:" + std::to_string(port)}).status,
              200);
    EXPECT_EQ(http_get(port, "/api/status").status, 200) << "an address";
    const json status = json::parse(http_get(port, "/api/status").body);
    EXPECT_EQ(status["server"]["rejected_host"], 3) << status.dump();
}

class VvrdRoles : public Vvrd {
  protected:
    int start_with_tokens() {
        std::ofstream(path("viewer.token")) << "viewer-secret-2\n";
        std::ofstream(path("vvrd.json")) << R"({
          "server": {"port": 0, "token": "op-secret-1",
                     "tokens": [{"name": "wall", "token_file": ")"
                                         << path("viewer.token") << R"(", "role": "viewer"},
                                {"name": "desk", "token": "op-secret-3", "role": "operator"}]},
          "sources": [{"id": "test", "input": "synthetic:left-box"}],
          "pipeline": {"brick_seconds": 1.0}, "render": {"width": 160, "height": 120}})";
        return start();
    }
};

TEST_F(VvrdRoles, AViewerWatchesButCannotControl) {
    const int port = start_with_tokens();
    auto viewer = WsClient::connect(port, "/ws?token=viewer-secret-2");
    ASSERT_TRUE(viewer);
    ASSERT_TRUE(next_image(*viewer)) << "a viewer gets images";
    for (const char* message :
         {R"({"type":"view","azimuth":30,"id":7})", R"({"type":"render","layout":"box"})",
          R"({"type":"playback","action":"pause"})"}) {
        ASSERT_TRUE(viewer->send_text(message));
        auto reply = next_of_type(*viewer, "error");
        ASSERT_TRUE(reply) << message;
        EXPECT_EQ((*reply)["error"], "role") << reply->dump();
        EXPECT_NE((*reply)["message"].get<std::string>().find("viewer"), std::string::npos)
            << reply->dump();
    }
    // Watching over HTTP: status, snapshot, MJPEG.
    const std::vector<std::string> auth = {"Authorization: Bearer viewer-secret-2"};
    EXPECT_EQ(http_get(port, "/api/status", auth).status, 200);
    EXPECT_EQ(http_get(port, "/api/snapshot.jpg", auth).status, 200);
    EXPECT_EQ(http_get(port, "/api/status").status, 401) << "without a token";

    for (const char* op : {"op-secret-1", "op-secret-3"}) {
        auto operator_ = WsClient::connect(port, std::string("/ws?token=") + op);
        ASSERT_TRUE(operator_) << op;
        ASSERT_TRUE(operator_->send_text(R"({"type":"view","azimuth":30,"id":8})"));
        auto ack = next_of_type(*operator_, "ack");
        ASSERT_TRUE(ack) << op;
        EXPECT_EQ((*ack)["id"], 8);
    }
    const json counters = server_counters(port);
    EXPECT_EQ(counters["rejected_role"], 3) << counters.dump();
}

TEST_F(VvrdRoles, TheViewerPageGetsTheTokenItPresentedAsACookie) {
    const int port = start_with_tokens();
    const auto page = http_get(port, "/?token=viewer-secret-2");
    ASSERT_EQ(page.status, 200);
    const std::string cookie = page.header("set-cookie");
    EXPECT_NE(cookie.find("vvr_token=viewer-secret-2"), std::string::npos) << cookie;
    EXPECT_NE(cookie.find("HttpOnly"), std::string::npos) << cookie;
    EXPECT_EQ(cookie.find("Secure"), std::string::npos) << "not over plain HTTP: " << cookie;
    // The page's own requests carry it; it gives the viewer role.
    auto ws = WsClient::connect(port, "/ws", "vvr.v1", {"Cookie: vvr_token=viewer-secret-2"});
    ASSERT_TRUE(ws);
    ASSERT_TRUE(ws->send_text(R"({"type":"view","azimuth":10})"));
    auto reply = next_of_type(*ws, "error");
    ASSERT_TRUE(reply);
    EXPECT_EQ((*reply)["error"], "role");
}

TEST_F(Vvrd, ControlMessagesOverTheRateGetARateError) {
    std::ofstream(path("vvrd.json")) << R"({
      "server": {"port": 0, "control_rate_hz": 2, "control_burst": 5},
      "pipeline": {"brick_seconds": 1.0}, "render": {"width": 160, "height": 120}})";
    const int port = start();
    auto ws = WsClient::connect(port, "/ws");
    ASSERT_TRUE(ws);
    ASSERT_TRUE(next_of_type(*ws, "hello"));
    const auto t0 = vvr::test::Clock::now();
    constexpr int kSent = 30;
    for (int i = 0; i < kSent; ++i) {
        ASSERT_TRUE(ws->send_text(R"({"type":"view","azimuth":)" + std::to_string(i) + R"(,"id":)" +
                                  std::to_string(i) + "}"));
    }
    int acks = 0;
    int rate = 0;
    const auto deadline = vvr::test::Clock::now() + 10s;
    while (acks + rate < kSent && vvr::test::Clock::now() < deadline) {
        auto m = ws->receive(5s);
        ASSERT_TRUE(m);
        if (m->binary) continue;
        const json j = json::parse(m->data);
        if (j["type"] == "ack") ++acks;
        if (j["type"] == "error") {
            EXPECT_EQ(j["error"], "rate") << j.dump();
            EXPECT_NE(j["message"].get<std::string>().find("/server/control_rate_hz"),
                      std::string::npos);
            ++rate;
        }
    }
    const double seconds = std::chrono::duration<double>(vvr::test::Clock::now() - t0).count();
    EXPECT_EQ(acks + rate, kSent) << "every message gets a reply";
    EXPECT_GE(acks, 5) << "the burst goes through";
    EXPECT_LE(acks, 5 + static_cast<int>(2.0 * seconds) + 1)
        << "then the rate, " << seconds << " s";
    EXPECT_GT(rate, 0);
    // The connection stays, and the budget comes back.
    std::this_thread::sleep_for(1100ms);
    ASSERT_TRUE(ws->send_text(R"({"type":"view","azimuth":1,"id":"later"})"));
    auto ack = next_of_type(*ws, "ack");
    ASSERT_TRUE(ack);
    EXPECT_EQ((*ack)["id"], "later");
}

TEST_F(Vvrd, ADeadClientsSlotIsFreedByTheKeepalive) {
    std::ofstream(path("vvrd.json")) << R"({
      "server": {"port": 0, "keepalive_s": 4, "max_clients": 1},
      "pipeline": {"brick_seconds": 1.0}, "render": {"width": 160, "height": 120}})";
    const int port = start();
    auto dead = WsClient::connect(port, "/ws");
    ASSERT_TRUE(dead);
    dead->answer_pings(false);
    const auto t0 = vvr::test::Clock::now();
    int code = 0;
    EXPECT_FALSE(WsClient::connect(port, "/ws", "vvr.v1", {}, 0, &code)) << "the one slot is taken";
    // The silent client reads (so the server's pings arrive) but never answers.
    bool freed = false;
    while (vvr::test::Clock::now() - t0 < scaled(12s)) {
        dead->receive(200ms);
        const json s = json::parse(http_get(port, "/api/status").body);
        if (s["server"]["ws_clients"] == 0) {
            freed = true;
            break;
        }
    }
    const double took = std::chrono::duration<double>(vvr::test::Clock::now() - t0).count();
    EXPECT_TRUE(freed) << "still connected after " << took << " s";
    EXPECT_GE(dead->pings(), 1) << "it was pinged first";
    EXPECT_LT(took, 4.0 + 3.0) << "within keepalive_s";
    EXPECT_GE(took, 1.5) << "not at once";
    auto next = WsClient::connect(port, "/ws");
    EXPECT_TRUE(next) << "the slot is free again";

    // A live client that answers stays past keepalive_s.
    ASSERT_TRUE(next);
    const auto t1 = vvr::test::Clock::now();
    while (vvr::test::Clock::now() - t1 < 6s) next->receive(200ms);
    EXPECT_FALSE(next->closed());
}

TEST_F(Vvrd, SnapshotsThatCannotBeRenderedInTimeGet503WithRetryAfter) {
    // A source that has no frames: its snapshot cannot be rendered; the wait
    // is longer than the library's idle timeout, which used to close it unanswered.
    std::ofstream(path("vvrd.json")) << R"({
      "server": {"port": 0, "snapshot_timeout_s": 6, "max_clients": 1},
      "sources": [{"id": "gone", "input": ")"
                                     << path("missing.avi") << R"("}],
      "render": {"width": 160, "height": 120}})";
    const int port = start();
    std::atomic<bool> done{false};
    vvr::test::HttpResponse snapshot;
    std::thread waiter([&] {
        snapshot = http_get(port, "/api/snapshot.jpg", {}, 20s);
        done = true;
    });
    std::this_thread::sleep_for(1s);
    int code = 0;
    EXPECT_FALSE(WsClient::connect(port, "/ws", "vvr.v1", {}, 0, &code))
        << "a waiting snapshot takes the one client place";
    EXPECT_EQ(http_get(port, "/stream.mjpg").status, 503);
    EXPECT_EQ(http_get(port, "/healthz").status, 200) << "plain requests are not clients";
    waiter.join();
    EXPECT_EQ(snapshot.status, 503);
    EXPECT_FALSE(snapshot.header("retry-after").empty());
    EXPECT_NE(snapshot.body.find("no image yet"), std::string::npos) << snapshot.body;
    EXPECT_NE(snapshot.body.find("6.0 s"), std::string::npos) << snapshot.body;
    EXPECT_TRUE(WsClient::connect(port, "/ws")) << "the place is free again";
}

// The config as a whole against the GPU, at start: rings that cannot fit
// are an error naming the keys, not a source failing brick after brick.
TEST_F(Vvrd, RingsThatCannotFitTheGpuRefuseToStartNamingTheKeys) {
    std::ofstream(path("budget.json")) << R"({"server": {"port": 0, "memory_budget_mb": 16},
      "sources": [{"id": "a", "input": "synthetic:left-box"},
                  {"id": "b", "input": "synthetic:fall"}]})";
    DaemonProcess budget(VVRD_EXE, {"--config", path("budget.json")}, {}, path("budget.log"));
    EXPECT_EQ(budget.wait(20s), 2);
    EXPECT_NE(budget.log().find("/server/memory_budget_mb"), std::string::npos) << budget.log();
    EXPECT_NE(budget.log().find("a "), std::string::npos) << "names each source's share";

    // 16 bricks of 10 s at 25 fps, and the growing one: a ring of 4250 frames,
    // deeper than a 3D texture can be.
    std::ofstream(path("deep.json")) << R"({"server": {"port": 0, "memory_budget_mb": 100000},
      "pipeline": {"brick_seconds": 10}, "render": {"bricks": 16}})";
    DaemonProcess deep(VVRD_EXE, {"--config", path("deep.json")}, {}, path("deep.log"));
    EXPECT_EQ(deep.wait(20s), 2);
    EXPECT_NE(deep.log().find("/render/bricks"), std::string::npos) << deep.log();
    EXPECT_NE(deep.log().find("4250 frames"), std::string::npos) << deep.log();
    EXPECT_NE(deep.log().find("/sources/0 (left-box)"), std::string::npos) << deep.log();
}

// Connections that never become a request, or whose upgrade is refused and
// dropped at once, close without a session of ours: the daemon goes on.
TEST_F(Vvrd, ConnectionsThatCloseWithoutARequestDoNotHurtIt) {
    const int port = start();
    for (int i = 0; i < 5; ++i) {
        { auto s = vvr::test::Socket::connect(port); }  // nothing sent
        {
            auto s = vvr::test::Socket::connect(port);
            ASSERT_TRUE(s);
            s->send_all("GET /api/sta");  // half a request line
        }
        {
            auto s = vvr::test::Socket::connect(port);
            ASSERT_TRUE(s);
            s->send_all(
                "GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
                "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: vvr.v1\r\n"
                "Origin: http://evil.example\r\n\r\n");
        }
    }
    std::this_thread::sleep_for(500ms);
    EXPECT_EQ(http_get(port, "/healthz").status, 200);
    auto ws = WsClient::connect(port, "/ws");
    ASSERT_TRUE(ws);
    EXPECT_TRUE(next_image(*ws));
}

}  // namespace
