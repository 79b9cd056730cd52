// GET /api/events and /api/events/ID/thumbnail.jpg through the real HTTP
// server, its backend's events fed into an EventHub directly.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "../e2e/net_client.hpp"
#include "test_events.hpp"
#include "vvr/server/event_hub.hpp"
#include "vvr/server/http_server.hpp"

namespace vvr::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using pipeline::Event;
using pipeline::EventPhase;
using pipeline::EventType;
using vvr::test::http_get;
using vvr::test::make_event;

class EventsBackend final : public StreamBackend {
  public:
    explicit EventsBackend(EventHub& hub) : hub_(hub) {}
    const std::vector<std::string>& source_ids() const override { return ids_; }
    StreamImagePtr latest(std::size_t) const override { return nullptr; }
    bool image_current(std::size_t) const override { return false; }
    void request_image(std::size_t) override {}
    void watch(std::size_t, int) override {}
    std::string control(std::size_t, const ControlMessage&) override { return "{}"; }
    std::string hello(std::size_t) const override { return "{}"; }
    std::string source_status(std::size_t) const override { return "{}"; }
    std::string api_status() const override { return "{}"; }
    std::string api_sources() const override { return "[]"; }
    std::string metrics() const override { return hub_.prometheus_text(); }
    std::optional<std::vector<std::uint8_t>> mask_view(std::size_t) const override {
        return std::nullopt;
    }
    Result<std::string> api_events(const EventQuery& q) const override {
        auto page = hub_.store().query(q);
        if (!page) return page.error();
        return events_json(*page);
    }
    std::optional<std::vector<std::uint8_t>> event_thumbnail(const std::string& id) const override {
        return hub_.store().thumbnail(id);
    }

  private:
    EventHub& hub_;
    std::vector<std::string> ids_{"gate", "door"};
};

class EventsHttp : public ::testing::Test {
  protected:
    void SetUp() override {
        dir_ = fs::path(::testing::TempDir()) / ("vvr_events_http_" + std::to_string(::getpid()));
        fs::remove_all(dir_);
        config::EventSettings es;
        es.store.dir = dir_.string();
        auto hub = EventHub::start(es);
        ASSERT_TRUE(hub.ok()) << hub.error().message;
        hub_ = std::move(hub).value();
        backend_ = std::make_unique<EventsBackend>(*hub_);
        config::ServerSettings ss;
        ss.port = 0;
        ss.tokens = {{"wall", "viewer-secret", "", config::TokenRole::viewer}};
        auto http = HttpServer::start(ss, *backend_);
        ASSERT_TRUE(http.ok()) << http.error().message;
        http_ = std::move(http).value();
    }
    void TearDown() override {
        if (http_) http_->stop();
        http_.reset();
        hub_.reset();
        fs::remove_all(dir_);
    }
    vvr::test::HttpResponse get(const std::string& target, bool token = true) {
        std::vector<std::string> h;
        if (token) h.push_back("Authorization: Bearer viewer-secret");
        return http_get(http_->port(), target, h);
    }

    fs::path dir_;
    std::unique_ptr<EventHub> hub_;
    std::unique_ptr<EventsBackend> backend_;
    std::unique_ptr<HttpServer> http_;
};

TEST_F(EventsHttp, PagesNewestFirstWithThumbnails) {
    cv::Mat thumb(40, 60, CV_8UC3, cv::Scalar(10, 200, 30));
    for (int n = 1; n <= 5; ++n)
        hub_->publish({EventPhase::opened, make_event("gate", n), n == 5 ? thumb : cv::Mat()});
    Event closed = make_event("gate", 5);
    closed.end_s = 9.0;
    hub_->publish({EventPhase::closed, closed, cv::Mat()});
    hub_->publish({EventPhase::opened, make_event("door", 1, EventType::fell), cv::Mat()});
    hub_->store().flush();

    auto r = get("/api/events?source=gate&limit=3");
    ASSERT_EQ(r.status, 200) << r.body;
    EXPECT_NE(r.header("content-type").find("application/json"), std::string::npos);
    const json page = json::parse(r.body);
    ASSERT_EQ(page["events"].size(), 3u);
    EXPECT_EQ(page["events"][0]["id"], "gate-5");
    EXPECT_EQ(page["events"][0]["phase"], "closed");
    EXPECT_EQ(page["events"][0]["end_s"], 9.0);
    EXPECT_EQ(page["events"][0]["thumbnail"], "/api/events/gate-5/thumbnail.jpg");
    EXPECT_TRUE(page["events"][1]["thumbnail"].is_null());
    EXPECT_EQ(page["events"][2]["id"], "gate-3");
    ASSERT_TRUE(page["next"].is_string());
    auto r2 = get("/api/events?source=gate&limit=3&before=" + page["next"].get<std::string>());
    ASSERT_EQ(r2.status, 200) << r2.body;
    const json page2 = json::parse(r2.body);
    ASSERT_EQ(page2["events"].size(), 2u);
    EXPECT_EQ(page2["events"][1]["id"], "gate-1");
    EXPECT_TRUE(page2["next"].is_null());

    const json fell = json::parse(get("/api/events?type=fell").body);
    ASSERT_EQ(fell["events"].size(), 1u);
    EXPECT_EQ(fell["events"][0]["source"], "door");
    const json window = json::parse(get("/api/events?source=gate&since=2&until=3").body);
    ASSERT_EQ(window["events"].size(), 2u);
    EXPECT_EQ(json::parse(get("/api/events").body)["events"].size(), 6u);

    auto jpeg = get("/api/events/gate-5/thumbnail.jpg");
    ASSERT_EQ(jpeg.status, 200);
    EXPECT_EQ(jpeg.header("content-type"), "image/jpeg");
    const cv::Mat decoded = cv::imdecode(
        std::vector<unsigned char>(jpeg.body.begin(), jpeg.body.end()), cv::IMREAD_COLOR);
    EXPECT_EQ(decoded.cols, 60);
    EXPECT_EQ(get("/api/events/gate-4/thumbnail.jpg").status, 404);
    EXPECT_EQ(get("/api/events/nothing/thumbnail.jpg").status, 404);

    const std::string metrics = backend_->metrics();
    EXPECT_NE(metrics.find("vvr_events_total{source=\"gate\",type=\"entered\"} 5"),
              std::string::npos)
        << metrics;
    EXPECT_NE(metrics.find("vvr_events_total{source=\"door\",type=\"fell\"} 1"), std::string::npos);
    EXPECT_NE(metrics.find("vvr_event_thumbnails_dropped_total 0"), std::string::npos);
}

TEST_F(EventsHttp, BadParametersAreNamedAndUnknownSourcesNotFound) {
    for (const auto& [query, name] :
         std::vector<std::pair<std::string, std::string>>{{"limit=0", "limit:"},
                                                          {"limit=501", "limit:"},
                                                          {"limit=ten", "limit:"},
                                                          {"since=yesterday", "since:"},
                                                          {"until=1e999", "until:"},
                                                          {"since=5&until=4", "until:"},
                                                          {"type=exploded", "type:"},
                                                          {"before=garbage", "before:"},
                                                          {"source=a%20b", "source:"}}) {
        auto r = get("/api/events?" + query);
        EXPECT_EQ(r.status, 400) << query << ": " << r.body;
        EXPECT_EQ(r.body.rfind(name, 0), 0u) << query << ": " << r.body;
    }
    auto r = get("/api/events?source=nowhere");
    EXPECT_EQ(r.status, 404);
    EXPECT_NE(r.body.find("nowhere"), std::string::npos);
    EXPECT_NE(r.body.find("gate, door"), std::string::npos);
}

TEST_F(EventsHttp, TheRoutesNeedAToken) {
    EXPECT_EQ(get("/api/events", false).status, 401);
    EXPECT_EQ(get("/api/events/gate-1/thumbnail.jpg", false).status, 401);
    EXPECT_EQ(get("/api/events?token=viewer-secret", false).status, 200);
}

}  // namespace
}  // namespace vvr::server

namespace vvr::server {
namespace {

// What the wall shows of a source's events: counts per type, how many are
// open, the newest; another source's are its own.
TEST_F(EventsHttp, TheWallsSummaryCountsOpenAndNewestPerType) {
    Event first = make_event("gate", 1, EventType::fell);
    Event second = make_event("gate", 2, EventType::fell);
    hub_->publish({EventPhase::opened, first, {}});
    hub_->publish({EventPhase::opened, second, {}});
    hub_->publish({EventPhase::opened, make_event("gate", 3, EventType::entered), {}});
    hub_->publish({EventPhase::opened, make_event("door", 4, EventType::fell), {}});
    json s = hub_->summary("gate");
    ASSERT_TRUE(s.contains("fell")) << s.dump();
    EXPECT_EQ(s["fell"]["count"], 2);
    EXPECT_EQ(s["fell"]["open"], 2);
    EXPECT_EQ(s["fell"]["newest"]["id"], "gate-2");
    EXPECT_EQ(s["fell"]["newest"]["thumbnail"], "/api/events/gate-2/thumbnail.jpg");
    EXPECT_EQ(s["entered"]["count"], 1);
    EXPECT_FALSE(s.contains("abandoned"));

    // The newest fall closes, then updates of the older one: still the newest is the newer.
    second.end_s = second.start_s + 4.0;
    hub_->publish({EventPhase::closed, second, {}});
    first.last_frame += 10;
    hub_->publish({EventPhase::updated, first, {}});
    s = hub_->summary("gate");
    EXPECT_EQ(s["fell"]["count"], 2) << "closing or updating counts nothing new";
    EXPECT_EQ(s["fell"]["open"], 1);
    EXPECT_EQ(s["fell"]["newest"]["id"], "gate-2");
    EXPECT_FALSE(s["fell"]["newest"]["end_s"].is_null());

    const json door = hub_->summary("door");
    EXPECT_EQ(door["fell"]["count"], 1);
    EXPECT_FALSE(door.contains("entered"));
    EXPECT_TRUE(hub_->summary("nowhere").empty());
}

}  // namespace
}  // namespace vvr::server
