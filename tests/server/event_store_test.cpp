// The event store (event_store.hpp): upserts, queries and pages, retention,
// restarts, and a full queue that drops thumbnails before events.

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>

#include "test_events.hpp"
#include "vvr/server/event_store.hpp"

namespace vvr::server {
namespace {

namespace fs = std::filesystem;
using pipeline::Event;
using pipeline::EventPhase;
using pipeline::EventType;
using pipeline::EventUpdate;

class TempDir {
  public:
    TempDir() {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        path_ = fs::path(::testing::TempDir()) /
                (std::string("vvr_store_") + info->name() + "_" + std::to_string(::getpid()));
        fs::remove_all(path_);
    }
    ~TempDir() { fs::remove_all(path_); }
    std::string str() const { return path_.string(); }

  private:
    fs::path path_;
};

double now_s() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

// Ten seconds apart (the queries below ask for 30 to 90 s).
Event make_event(const std::string& source, int n, EventType type = EventType::entered,
                 std::optional<double> wall = std::nullopt) {
    return vvr::test::make_event(source, n, type, 10.0, wall);
}

cv::Mat thumbnail(int w = 64, int h = 48) {
    cv::Mat m(h, w, CV_8UC3);
    cv::randu(m, 0, 255);
    return m;
}

std::unique_ptr<EventStore> open_store(const std::string& dir, int queue = 256,
                                       double retain_mb = 1024.0, double retain_days = 30.0) {
    EventStore::Options o;
    o.settings.dir = dir;
    o.settings.queue = queue;
    o.settings.retain_mb = retain_mb;
    o.settings.retain_days = retain_days;
    auto s = EventStore::open(o);
    EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error().message);
    return s.ok() ? std::move(s).value() : nullptr;
}

std::vector<std::string> ids_of(const EventPage& p) {
    std::vector<std::string> out;
    for (const auto& e : p.events) out.push_back(e.event.id);
    return out;
}

TEST(EventStore, AnEventsPhasesAreOneRow) {
    TempDir dir;
    auto store = open_store(dir.str());
    ASSERT_TRUE(store);
    EXPECT_TRUE(fs::exists(dir.str() + "/events.sqlite"));
    Event e = make_event("gate", 1);
    store->put({EventPhase::opened, e, thumbnail()});
    e.last_frame += 10;
    e.bbox.width = 50;
    store->put({EventPhase::updated, e, cv::Mat()});
    e.end_s = 14.0;
    e.last_frame += 90;
    store->put({EventPhase::closed, e, cv::Mat()});
    store->flush();
    auto page = store->query({});
    ASSERT_TRUE(page.ok()) << page.error().message;
    ASSERT_EQ(page->events.size(), 1u);
    EXPECT_EQ(page->events[0].event, e);
    EXPECT_EQ(page->events[0].phase, EventPhase::closed);
    EXPECT_TRUE(page->events[0].thumbnail);
    EXPECT_FALSE(page->next);
    const auto jpeg = store->thumbnail(e.id);
    ASSERT_TRUE(jpeg);
    const cv::Mat decoded = cv::imdecode(*jpeg, cv::IMREAD_COLOR);
    EXPECT_EQ(decoded.cols, 64);
    EXPECT_EQ(decoded.rows, 48);
    EXPECT_FALSE(store->thumbnail("gate-2"));
    EXPECT_FALSE(store->find("gate-2"));
    ASSERT_TRUE(store->find(e.id));
    EXPECT_EQ(store->find(e.id)->event, e);
    const auto c = store->counters();
    EXPECT_EQ(c.updates, 3u);
    EXPECT_EQ(c.written, 3u);
    EXPECT_EQ(c.thumbnails_dropped, 0u);
    EXPECT_EQ(c.events_dropped, 0u);
}

TEST(EventStore, QueriesFilterAndPageNewestFirst) {
    TempDir dir;
    auto store = open_store(dir.str());
    ASSERT_TRUE(store);
    // gate: a file (media time 10 s apart); door: live (wall times).
    for (int n = 1; n <= 12; ++n) {
        store->put({EventPhase::opened,
                    make_event("gate", n, n % 3 == 0 ? EventType::stopped : EventType::entered),
                    cv::Mat()});
    }
    const double t0 = 1.7e9;
    for (int n = 1; n <= 3; ++n)
        store->put({EventPhase::opened, make_event("door", n, EventType::fell, t0 + n), cv::Mat()});
    store->flush();

    EventQuery q;
    q.source = "gate";
    q.limit = 5;
    auto p1 = store->query(q);
    ASSERT_TRUE(p1.ok());
    EXPECT_EQ(ids_of(*p1),
              (std::vector<std::string>{"gate-12", "gate-11", "gate-10", "gate-9", "gate-8"}));
    ASSERT_TRUE(p1->next);
    q.before = *p1->next;
    auto p2 = store->query(q);
    ASSERT_TRUE(p2.ok());
    EXPECT_EQ(ids_of(*p2),
              (std::vector<std::string>{"gate-7", "gate-6", "gate-5", "gate-4", "gate-3"}));
    q.before = *p2->next;
    auto p3 = store->query(q);
    ASSERT_TRUE(p3.ok());
    EXPECT_EQ(ids_of(*p3), (std::vector<std::string>{"gate-2", "gate-1"}));
    EXPECT_FALSE(p3->next);

    EventQuery typed;
    typed.source = "gate";
    typed.type = EventType::stopped;
    typed.since = 30.0;  // media seconds for a file
    typed.until = 90.0;
    auto t = store->query(typed);
    ASSERT_TRUE(t.ok());
    EXPECT_EQ(ids_of(*t), (std::vector<std::string>{"gate-9", "gate-6", "gate-3"}));

    EventQuery live;
    live.source = "door";
    live.since = t0 + 2;  // Unix seconds for a live source
    auto l = store->query(live);
    ASSERT_TRUE(l.ok());
    EXPECT_EQ(ids_of(*l), (std::vector<std::string>{"door-3", "door-2"}));

    EventQuery none;
    none.source = "nowhere";
    EXPECT_TRUE(store->query(none)->events.empty());

    EventQuery bad;
    for (const char* cursor : {"x", "1:", ":1", "1:-2", "abc:1", "1e400:1", "1:2:3"}) {
        bad.before = cursor;
        EXPECT_FALSE(store->query(bad).ok()) << cursor;
    }
}

TEST(EventStore, ARestartKeepsTheHistory) {
    TempDir dir;
    Event e = make_event("gate", 1);
    {
        auto store = open_store(dir.str());
        ASSERT_TRUE(store);
        store->put({EventPhase::opened, e, thumbnail()});
        // No flush: closing writes what is queued.
    }
    auto store = open_store(dir.str());
    ASSERT_TRUE(store);
    auto page = store->query({});
    ASSERT_TRUE(page.ok());
    ASSERT_EQ(page->events.size(), 1u);
    EXPECT_EQ(page->events[0].event, e);
    EXPECT_TRUE(store->thumbnail(e.id));
    // It closes after the restart: the same row.
    e.end_s = 12.0;
    store->put({EventPhase::closed, e, cv::Mat()});
    store->flush();
    page = store->query({});
    ASSERT_EQ(page->events.size(), 1u);
    EXPECT_EQ(page->events[0].phase, EventPhase::closed);
    EXPECT_EQ(page->events[0].event.end_s, 12.0);
}

TEST(EventStore, RetentionDeletesOldEventsAtOpen) {
    TempDir dir;
    const double now = now_s();
    {
        auto store = open_store(dir.str());
        ASSERT_TRUE(store);
        store->put({EventPhase::opened,
                    make_event("door", 1, EventType::entered, now - 40 * 86400.0), thumbnail()});
        store->put({EventPhase::opened,
                    make_event("door", 2, EventType::entered, now - 10 * 86400.0), cv::Mat()});
        store->put({EventPhase::opened, make_event("gate", 3), cv::Mat()});  // written now
    }
    auto store = open_store(dir.str(), 256, 1024.0, 30.0);
    ASSERT_TRUE(store);
    // door-2 files under its wall time (Unix seconds), gate-3 under its media time (30 s).
    EXPECT_EQ(ids_of(*store->query({})), (std::vector<std::string>{"door-2", "gate-3"}));
    EXPECT_FALSE(store->thumbnail("door-1"));
    EXPECT_EQ(store->counters().retention_deleted, 1u);
}

TEST(EventStore, RetentionKeepsTheStoreUnderItsSize) {
    TempDir dir;
    constexpr int kEvents = 40;
    {
        auto store = open_store(dir.str());
        ASSERT_TRUE(store);
        // Noise does not compress: about 60 KB a thumbnail, 2.4 MB in all.
        for (int n = 1; n <= kEvents; ++n)
            store->put({EventPhase::opened, make_event("gate", n), thumbnail(320, 240)});
        store->flush();
        EXPECT_GT(store->size_bytes(), 2u << 20);
    }
    auto store = open_store(dir.str(), 256, 1.0);
    ASSERT_TRUE(store);
    EXPECT_LE(store->size_bytes(), 1u << 20);
    EXPECT_LE(fs::file_size(store->path()), 1u << 20);
    EventQuery q;
    q.limit = 500;
    const auto left = ids_of(*store->query(q));
    ASSERT_FALSE(left.empty());
    ASSERT_LT(left.size(), static_cast<std::size_t>(kEvents));
    // The newest kept, the oldest gone.
    EXPECT_EQ(left.front(), "gate-40");
    EXPECT_EQ(left.back(), "gate-" + std::to_string(kEvents - static_cast<int>(left.size()) + 1));
    EXPECT_EQ(store->counters().retention_deleted, kEvents - left.size());
}

// A burst into a small queue, with thumbnails big enough that the writer
// (which encodes them) falls behind at once: records are kept, thumbnails go.
TEST(EventStore, AFullQueueDropsThumbnailsFirst) {
    TempDir dir;
    constexpr int kQueue = 4;
    constexpr int kBurst = kQueue * EventStore::kRecordFactor;  // every record fits
    auto store = open_store(dir.str(), kQueue);
    ASSERT_TRUE(store);
    const cv::Mat big = thumbnail(1920, 1080);
    for (int n = 1; n <= kBurst; ++n) store->put({EventPhase::opened, make_event("gate", n), big});
    store->flush();
    const auto c = store->counters();
    EXPECT_EQ(c.events_dropped, 0u);
    EXPECT_GE(c.thumbnails_dropped, 1u);
    EventQuery q;
    q.limit = 500;
    const auto page = store->query(q);
    ASSERT_EQ(page->events.size(), static_cast<std::size_t>(kBurst));
    std::size_t with_thumb = 0;
    for (const auto& e : page->events) with_thumb += e.thumbnail ? 1 : 0;
    EXPECT_EQ(with_thumb + c.thumbnails_dropped, static_cast<std::size_t>(kBurst));
    EXPECT_GE(with_thumb, 1u);
}

TEST(EventStore, BeyondTheRecordsEventsAreDroppedAndCounted) {
    TempDir dir;
    constexpr int kQueue = 1;
    constexpr int kBurst = 40;
    auto store = open_store(dir.str(), kQueue);
    ASSERT_TRUE(store);
    const cv::Mat big = thumbnail(1920, 1080);
    for (int n = 1; n <= kBurst; ++n) store->put({EventPhase::opened, make_event("gate", n), big});
    // An update of a waiting event takes its place and is not lost.
    Event last = make_event("gate", kBurst);
    last.end_s = 1.0;
    store->put({EventPhase::closed, last, cv::Mat()});
    store->flush();
    const auto c = store->counters();
    EXPECT_GE(c.events_dropped, 1u);
    EventQuery q;
    q.limit = 500;
    const auto page = store->query(q);
    // Every update written or counted (the closing one may bring back a dropped event).
    EXPECT_LE(page->events.size(), static_cast<std::size_t>(kBurst));
    EXPECT_GE(page->events.size() + c.events_dropped, static_cast<std::size_t>(kBurst));
    const auto kept = store->find(last.id);
    if (kept) {
        EXPECT_EQ(kept->phase, EventPhase::closed);
        EXPECT_EQ(kept->event, last);
    }
}

TEST(EventStore, CorruptRowsAreSkipped) {
    TempDir dir;
    {
        auto store = open_store(dir.str());
        ASSERT_TRUE(store);
        for (int n = 1; n <= 3; ++n)
            store->put({EventPhase::opened, make_event("gate", n), cv::Mat()});
    }
    {
        sqlite3* db = nullptr;
        ASSERT_EQ(sqlite3_open((dir.str() + "/events.sqlite").c_str(), &db), SQLITE_OK);
        ASSERT_EQ(sqlite3_exec(db,
                               "UPDATE events SET json = '{not json' WHERE id = 'gate-2';"
                               "UPDATE events SET phase = 'exploded' WHERE id = 'gate-1';",
                               nullptr, nullptr, nullptr),
                  SQLITE_OK);
        sqlite3_close(db);
    }
    auto store = open_store(dir.str());
    ASSERT_TRUE(store);
    auto page = store->query({});
    ASSERT_TRUE(page.ok());
    EXPECT_EQ(ids_of(*page), std::vector<std::string>{"gate-3"});
    EXPECT_EQ(store->counters().corrupt_rows, 2u);
    EXPECT_FALSE(store->find("gate-2"));
}

TEST(EventStore, AnUnusableFolderIsAnErrorNamingIt) {
    TempDir dir;
    fs::create_directories(dir.str());
    const std::string file = dir.str() + "/plain-file";
    {
        std::FILE* f = std::fopen(file.c_str(), "w");
        std::fclose(f);
    }
    EventStore::Options o;
    o.settings.dir = file + "/events";
    auto s = EventStore::open(o);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.error().message.find("/events/store/dir"), std::string::npos) << s.error().message;
    EXPECT_NE(s.error().message.find(file), std::string::npos) << s.error().message;
}

TEST(EventStore, TheDefaultFolderFollowsXdg) {
    const char* xdg = std::getenv("XDG_STATE_HOME");
    const std::string saved = xdg ? xdg : "";
    ::setenv("XDG_STATE_HOME", "/srv/state", 1);
    EXPECT_EQ(default_event_dir(), "/srv/state/vvr");
    ::unsetenv("XDG_STATE_HOME");
    ::setenv("HOME", std::getenv("HOME") ? std::getenv("HOME") : "/home/x", 1);
    EXPECT_EQ(default_event_dir(), std::string(std::getenv("HOME")) + "/.local/state/vvr");
    if (xdg) ::setenv("XDG_STATE_HOME", saved.c_str(), 1);
}

}  // namespace
}  // namespace vvr::server
