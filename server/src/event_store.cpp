#include "vvr/server/event_store.hpp"

#include <spdlog/spdlog.h>
#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "vvr/server/jpeg.hpp"

namespace vvr::server {

namespace {

using pipeline::EventPhase;
using pipeline::EventUpdate;

double unix_now() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

// The time an event is filed under (the header's "Times").
double event_time(const pipeline::Event& e) { return e.wall_start ? *e.wall_start : e.start_s; }

std::string cursor_of(double t, std::int64_t seq) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g:%lld", t, static_cast<long long>(seq));
    return buf;
}

std::optional<EventPhase> parse_phase(std::string_view s) {
    for (const EventPhase p : {EventPhase::opened, EventPhase::updated, EventPhase::closed}) {
        if (s == pipeline::to_string(p)) return p;
    }
    return std::nullopt;
}

struct DbCloser {
    void operator()(sqlite3* db) const noexcept { sqlite3_close_v2(db); }
};
struct StmtFinalizer {
    void operator()(sqlite3_stmt* s) const noexcept { sqlite3_finalize(s); }
};
using StmtPtr = std::unique_ptr<sqlite3_stmt, StmtFinalizer>;

// One prepared statement in use: reset and its bindings cleared when done.
class Bound {
  public:
    explicit Bound(sqlite3_stmt* s) : s_(s) {}
    ~Bound() {
        sqlite3_reset(s_);
        sqlite3_clear_bindings(s_);
    }
    Bound(const Bound&) = delete;
    Bound& operator=(const Bound&) = delete;

    void text(int i, const std::string& v) {
        sqlite3_bind_text(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    }
    void real(int i, double v) { sqlite3_bind_double(s_, i, v); }
    void real(int i, const std::optional<double>& v) {
        if (v) sqlite3_bind_double(s_, i, *v);
    }
    void integer(int i, std::int64_t v) { sqlite3_bind_int64(s_, i, v); }
    void blob(int i, const std::vector<std::uint8_t>& v) {
        sqlite3_bind_blob(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    }
    int step() { return sqlite3_step(s_); }
    sqlite3_stmt* get() const { return s_; }

  private:
    sqlite3_stmt* s_;
};

constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS events (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    source TEXT NOT NULL,
    type TEXT NOT NULL,
    phase TEXT NOT NULL,
    t REAL NOT NULL,
    start_s REAL NOT NULL,
    end_s REAL,
    first_frame INTEGER NOT NULL,
    last_frame INTEGER NOT NULL,
    wall_start REAL,
    wall_end REAL,
    bbox_x INTEGER NOT NULL, bbox_y INTEGER NOT NULL, bbox_w INTEGER NOT NULL,
    bbox_h INTEGER NOT NULL,
    track INTEGER NOT NULL,
    score REAL NOT NULL,
    inserted REAL NOT NULL,
    json TEXT NOT NULL);
CREATE INDEX IF NOT EXISTS events_by_time ON events (t, seq);
CREATE INDEX IF NOT EXISTS events_by_source ON events (source, t, seq);
CREATE TABLE IF NOT EXISTS thumbnails (
    event_id TEXT PRIMARY KEY REFERENCES events (id) ON DELETE CASCADE,
    jpeg BLOB NOT NULL);
)sql";

constexpr const char* kUpsert = R"sql(
INSERT INTO events (id, source, type, phase, t, start_s, end_s, first_frame, last_frame,
                    wall_start, wall_end, bbox_x, bbox_y, bbox_w, bbox_h, track, score,
                    inserted, json)
VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19)
ON CONFLICT (id) DO UPDATE SET
    source = excluded.source, type = excluded.type, phase = excluded.phase, t = excluded.t,
    start_s = excluded.start_s, end_s = excluded.end_s, first_frame = excluded.first_frame,
    last_frame = excluded.last_frame, wall_start = excluded.wall_start,
    wall_end = excluded.wall_end, bbox_x = excluded.bbox_x, bbox_y = excluded.bbox_y,
    bbox_w = excluded.bbox_w, bbox_h = excluded.bbox_h, track = excluded.track,
    score = excluded.score, json = excluded.json
)sql";

// Every filter optional (NULL: any); the cursor is (t, seq) of the last row shown.
constexpr const char* kQuery = R"sql(
SELECT seq, t, id, phase, json, EXISTS (SELECT 1 FROM thumbnails WHERE event_id = events.id)
FROM events
WHERE (?1 IS NULL OR source = ?1) AND (?2 IS NULL OR t >= ?2) AND (?3 IS NULL OR t <= ?3)
  AND (?4 IS NULL OR type = ?4) AND (?5 IS NULL OR t < ?5 OR (t = ?5 AND seq < ?6))
ORDER BY t DESC, seq DESC
LIMIT ?7
)sql";

}  // namespace

// A connection and its statements (RAII: statements finalised before the handle closes).
struct EventStore::Db {
    std::unique_ptr<sqlite3, DbCloser> db;
    StmtPtr upsert, thumb_put, query, find, thumb_get, page_count, free_count;

    Status exec(const char* sql) {
        char* msg = nullptr;
        if (sqlite3_exec(db.get(), sql, nullptr, nullptr, &msg) != SQLITE_OK) {
            std::string text = msg ? msg : sqlite3_errmsg(db.get());
            sqlite3_free(msg);
            return runtime_error(text);
        }
        return {};
    }

    Result<StmtPtr> prepare(const char* sql) {
        sqlite3_stmt* s = nullptr;
        if (sqlite3_prepare_v3(db.get(), sql, -1, SQLITE_PREPARE_PERSISTENT, &s, nullptr) !=
            SQLITE_OK) {
            return runtime_error(sqlite3_errmsg(db.get()));
        }
        return StmtPtr(s);
    }

    std::string error() const { return sqlite3_errmsg(db.get()); }

    std::int64_t pragma_int(sqlite3_stmt* s) {
        Bound b(s);
        return b.step() == SQLITE_ROW ? sqlite3_column_int64(s, 0) : 0;
    }

    std::uint64_t used_bytes() {
        const std::int64_t pages = pragma_int(page_count.get()) - pragma_int(free_count.get());
        return static_cast<std::uint64_t>(std::max<std::int64_t>(pages, 0)) *
               static_cast<std::uint64_t>(page_size);
    }

    std::int64_t page_size = 4096;

    ~Db() {
        // Statements first, then the connection.
        upsert.reset();
        thumb_put.reset();
        query.reset();
        find.reset();
        thumb_get.reset();
        page_count.reset();
        free_count.reset();
    }
};

namespace {

Result<std::unique_ptr<EventStore::Db>> open_db(const std::string& path, bool writer) {
    auto d = std::make_unique<EventStore::Db>();
    sqlite3* raw = nullptr;
    const int rc =
        sqlite3_open_v2(path.c_str(), &raw,
                        SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
    d->db.reset(raw);
    if (rc != SQLITE_OK) {
        return runtime_error(path + ": " + (raw ? d->error() : std::string(sqlite3_errstr(rc))));
    }
    sqlite3_busy_timeout(raw, 5000);
    auto fail = [&](const std::string& what) { return runtime_error(path + ": " + what); };
    if (writer) {
        // auto_vacuum only takes effect on a new file, before its first table.
        for (const char* sql : {"PRAGMA auto_vacuum = INCREMENTAL", "PRAGMA journal_mode = WAL",
                                "PRAGMA synchronous = NORMAL", "PRAGMA foreign_keys = ON"}) {
            if (Status s = d->exec(sql); !s) return fail(s.error().message);
        }
        if (Status s = d->exec(kSchema); !s) return fail(s.error().message);
    } else {
        if (Status s = d->exec("PRAGMA foreign_keys = ON"); !s) return fail(s.error().message);
    }
    struct Want {
        StmtPtr* out;
        const char* sql;
    };
    for (const Want& w :
         {Want{&d->upsert, kUpsert},
          Want{&d->thumb_put, "INSERT OR REPLACE INTO thumbnails (event_id, jpeg) VALUES (?1, ?2)"},
          Want{&d->query, kQuery},
          Want{&d->find,
               "SELECT seq, t, id, phase, json, EXISTS (SELECT 1 FROM thumbnails WHERE event_id "
               "= events.id) FROM events WHERE id = ?1"},
          Want{&d->thumb_get, "SELECT jpeg FROM thumbnails WHERE event_id = ?1"},
          Want{&d->page_count, "PRAGMA page_count"},
          Want{&d->free_count, "PRAGMA freelist_count"}}) {
        auto s = d->prepare(w.sql);
        if (!s) return fail(s.error().message);
        *w.out = std::move(s).value();
    }
    {
        StmtPtr ps;
        auto s = d->prepare("PRAGMA page_size");
        if (!s) return fail(s.error().message);
        ps = std::move(s).value();
        d->page_size = d->pragma_int(ps.get());
    }
    return d;
}

// A row of the query or find statements, checked: its JSON must be an event
// with the row's id. None (and a log) for a row that is not.
std::optional<StoredEvent> read_row(sqlite3_stmt* s, const std::string& path) {
    const auto text = [&](int col) -> std::optional<std::string> {
        const unsigned char* p = sqlite3_column_text(s, col);
        if (!p) return std::nullopt;
        return std::string(reinterpret_cast<const char*>(p),
                           static_cast<std::size_t>(sqlite3_column_bytes(s, col)));
    };
    const std::int64_t seq = sqlite3_column_int64(s, 0);
    const auto id = text(2);
    const auto phase_text = text(3);
    const auto json_text = text(4);
    auto skip = [&](const std::string& why) {
        spdlog::warn("event store {}: row {} skipped: {}", path, seq, why);
        return std::nullopt;
    };
    if (!id || !phase_text || !json_text) return skip("a column is missing");
    const auto phase = parse_phase(*phase_text);
    if (!phase) return skip("unknown phase \"" + phase_text->substr(0, 40) + "\"");
    const nlohmann::json j = nlohmann::json::parse(*json_text, nullptr, false);
    if (j.is_discarded()) return skip("its JSON does not parse");
    auto event = pipeline::event_from_json(j);
    if (!event) return skip(event.error().message);
    if (event->id != *id) return skip("its JSON is of another event");
    return StoredEvent{std::move(event).value(), *phase, sqlite3_column_int(s, 5) != 0};
}

}  // namespace

std::string default_event_dir() {
    const char* xdg = std::getenv("XDG_STATE_HOME");
    if (xdg && *xdg == '/') return std::string(xdg) + "/vvr";
    const char* home = std::getenv("HOME");
    if (home && *home) return std::string(home) + "/.local/state/vvr";
    return "vvr-state";
}

bool parse_event_cursor(const std::string& text, double* t, std::int64_t* seq) {
    const auto colon = text.rfind(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 >= text.size() || text.size() > 64)
        return false;
    const std::string a = text.substr(0, colon);
    const std::string b = text.substr(colon + 1);
    if (a.find_first_not_of("0123456789+-.eE") != std::string::npos) return false;
    if (b.find_first_not_of("0123456789") != std::string::npos) return false;
    char* end = nullptr;
    const double tv = std::strtod(a.c_str(), &end);
    if (end != a.c_str() + a.size() || !std::isfinite(tv)) return false;
    end = nullptr;
    const long long sv = std::strtoll(b.c_str(), &end, 10);
    if (end != b.c_str() + b.size() || sv < 0) return false;
    *t = tv;
    *seq = sv;
    return true;
}

EventStore::EventStore(const Options& options) : options_(options) {}

Result<std::unique_ptr<EventStore>> EventStore::open(const Options& options) {
    namespace fs = std::filesystem;
    const std::string dir =
        options.settings.dir.empty() ? default_event_dir() : options.settings.dir;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) {
        return runtime_error("/events/store/dir: cannot create " + dir + ": " + ec.message());
    }
    std::unique_ptr<EventStore> store(new EventStore(options));
    store->path_ = (fs::path(dir) / "events.sqlite").string();
    auto writer = open_db(store->path_, true);
    if (!writer) return runtime_error("/events/store/dir: " + writer.error().message);
    store->writer_ = std::move(writer).value();
    auto reader = open_db(store->path_, false);
    if (!reader) return runtime_error("/events/store/dir: " + reader.error().message);
    store->reader_ = std::move(reader).value();
    store->apply_retention();
    store->thread_ = std::thread([s = store.get()] { s->run(); });
    return store;
}

EventStore::~EventStore() {
    {
        std::lock_guard lock(mu_);
        stop_ = true;
    }
    wake_.notify_all();
    if (thread_.joinable()) thread_.join();
}

void EventStore::put(const EventUpdate& update) {
    std::unique_lock lock(mu_);
    ++counters_.updates;
    ++put_seq_;
    const std::size_t cap = static_cast<std::size_t>(std::max(1, options_.settings.queue));
    const bool has_thumb = !update.thumbnail.empty();
    if (queue_.size() < cap) {
        queue_.push_back(update);
    } else if (queue_.size() < cap * kRecordFactor) {
        queue_.push_back({update.phase, update.event, cv::Mat()});
        if (has_thumb) ++counters_.thumbnails_dropped;
    } else {
        // The store keeps only an event's newest state: a waiting update of
        // the same event can take this one's place.
        auto same = std::find_if(queue_.rbegin(), queue_.rend(), [&](const EventUpdate& u) {
            return u.event.id == update.event.id;
        });
        if (has_thumb) ++counters_.thumbnails_dropped;
        if (same != queue_.rend()) {
            same->phase = update.phase;
            same->event = update.event;
        } else {
            ++counters_.events_dropped;
        }
        return;
    }
    lock.unlock();
    wake_.notify_one();
}

void EventStore::flush() {
    std::unique_lock lock(mu_);
    const std::uint64_t target = put_seq_;
    written_.wait(lock, [&] { return done_seq_ >= target || (stop_ && queue_.empty()); });
}

void EventStore::run() {
    auto next_retention = std::chrono::steady_clock::now() +
                          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(options_.retention_interval_s));
    std::unique_lock lock(mu_);
    while (true) {
        wake_.wait_until(lock, next_retention, [&] { return stop_ || !queue_.empty(); });
        if (!queue_.empty()) {
            std::deque<EventUpdate> batch;
            batch.swap(queue_);
            const std::uint64_t upto = put_seq_;
            lock.unlock();
            write_batch(batch);
            batch.clear();  // the thumbnails' memory, outside the lock
            lock.lock();
            done_seq_ = upto;
            written_.notify_all();
            continue;  // drain first
        }
        if (stop_) break;
        if (std::chrono::steady_clock::now() >= next_retention) {
            lock.unlock();
            apply_retention();
            lock.lock();
            next_retention = std::chrono::steady_clock::now() +
                             std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                 std::chrono::duration<double>(options_.retention_interval_s));
        }
    }
    done_seq_ = put_seq_;
    written_.notify_all();
}

void EventStore::write_batch(std::deque<EventUpdate>& batch) {
    static thread_local std::optional<JpegEncoder> encoder;
    if (!encoder) {
        auto e = JpegEncoder::create();
        if (e) encoder.emplace(std::move(e).value());
    }
    // Thumbnails first, outside the transaction: encoding is the slow part.
    std::vector<std::optional<std::vector<std::uint8_t>>> jpegs(batch.size());
    for (std::size_t i = 0; i < batch.size(); ++i) {
        if (batch[i].thumbnail.empty() || !encoder) continue;
        auto jpeg = encoder->encode(batch[i].thumbnail, options_.jpeg_quality);
        if (jpeg) {
            jpegs[i] = std::move(jpeg).value();
        } else {
            spdlog::warn("event {}: thumbnail not stored: {}", batch[i].event.id,
                         jpeg.error().message);
        }
    }
    Db& d = *writer_;
    const double now = unix_now();
    std::uint64_t ok = 0;
    std::uint64_t failed = 0;
    std::string first_error;
    (void)d.exec("BEGIN IMMEDIATE");
    for (std::size_t i = 0; i < batch.size(); ++i) {
        const pipeline::Event& e = batch[i].event;
        bool good = true;
        {
            Bound b(d.upsert.get());
            b.text(1, e.id);
            b.text(2, e.source);
            b.text(3, pipeline::to_string(e.type));
            b.text(4, pipeline::to_string(batch[i].phase));
            b.real(5, event_time(e));
            b.real(6, e.start_s);
            b.real(7, e.end_s);
            b.integer(8, e.first_frame);
            b.integer(9, e.last_frame);
            b.real(10, e.wall_start);
            b.real(11, e.wall_end);
            b.integer(12, e.bbox.x);
            b.integer(13, e.bbox.y);
            b.integer(14, e.bbox.width);
            b.integer(15, e.bbox.height);
            b.integer(16, e.track);
            b.real(17, e.score);
            b.real(18, now);
            b.text(19, pipeline::to_json(e).dump());
            good = b.step() == SQLITE_DONE;
        }
        if (good && jpegs[i]) {
            Bound b(d.thumb_put.get());
            b.text(1, e.id);
            b.blob(2, *jpegs[i]);
            good = b.step() == SQLITE_DONE;
        }
        if (good) {
            ++ok;
        } else {
            ++failed;
            if (first_error.empty()) first_error = d.error();
        }
    }
    if (Status s = d.exec("COMMIT"); !s) {
        failed += ok;
        ok = 0;
        first_error = s.error().message;
        (void)d.exec("ROLLBACK");
    }
    if (failed > 0)
        spdlog::warn("event store {}: {} writes failed: {}", path_, failed, first_error);
    std::lock_guard lock(mu_);
    counters_.written += ok;
    counters_.write_errors += failed;
}

void EventStore::apply_retention() {
    Db& d = *writer_;
    std::uint64_t deleted = 0;
    {
        // By age: wall time where known, else when the row was first written.
        const double cutoff = unix_now() - options_.settings.retain_days * 86400.0;
        char sql[128];
        std::snprintf(sql, sizeof sql,
                      "DELETE FROM events WHERE coalesce(wall_start, inserted) < %.17g", cutoff);
        if (Status s = d.exec(sql); !s) {
            spdlog::warn("event store {}: retention by age: {}", path_, s.error().message);
        }
        deleted += static_cast<std::uint64_t>(sqlite3_changes(d.db.get()));
    }
    // By size: the oldest (first written) first, a slice at a time.
    const auto limit = static_cast<std::uint64_t>(options_.settings.retain_mb * 1024.0 * 1024.0);
    for (int round = 0; round < 10000 && d.used_bytes() > limit; ++round) {
        if (Status s = d.exec("DELETE FROM events WHERE seq IN (SELECT seq FROM events ORDER BY "
                              "seq LIMIT 32)");
            !s) {
            spdlog::warn("event store {}: retention by size: {}", path_, s.error().message);
            break;
        }
        const int n = sqlite3_changes(d.db.get());
        if (n == 0) break;
        deleted += static_cast<std::uint64_t>(n);
        (void)d.exec("PRAGMA incremental_vacuum");
    }
    if (deleted > 0) {
        (void)d.exec("PRAGMA incremental_vacuum");
        (void)d.exec("PRAGMA wal_checkpoint(TRUNCATE)");
        spdlog::info("event store {}: {} old events deleted", path_, deleted);
    }
    std::lock_guard lock(mu_);
    counters_.retention_deleted += deleted;
}

Result<EventPage> EventStore::query(const EventQuery& q) const {
    double before_t = 0.0;
    std::int64_t before_seq = 0;
    if (q.before && !parse_event_cursor(*q.before, &before_t, &before_seq)) {
        return usage_error("before: not a cursor from an earlier page's \"next\"");
    }
    const int limit = std::clamp(q.limit, 1, EventQuery::kMaxLimit);
    EventPage page;
    std::uint64_t corrupt = 0;
    {
        std::lock_guard lock(read_mu_);
        Bound b(reader_->query.get());
        if (q.source) b.text(1, *q.source);
        b.real(2, q.since);
        b.real(3, q.until);
        if (q.type) b.text(4, pipeline::to_string(*q.type));
        if (q.before) {
            b.real(5, before_t);
            b.integer(6, before_seq);
        }
        // One more than asked: is there a next page? Skipped rows make a page shorter.
        b.integer(7, limit + 1);
        int rc;
        int rows = 0;
        double last_t = 0.0;
        std::int64_t last_seq = 0;
        while ((rc = b.step()) == SQLITE_ROW) {
            if (++rows > limit) {
                page.next = cursor_of(last_t, last_seq);
                break;
            }
            last_seq = sqlite3_column_int64(b.get(), 0);
            last_t = sqlite3_column_double(b.get(), 1);
            if (auto e = read_row(b.get(), path_)) {
                page.events.push_back(std::move(*e));
            } else {
                ++corrupt;
            }
        }
        if (rc != SQLITE_ROW && rc != SQLITE_DONE) {
            return runtime_error("event store " + path_ + ": " + reader_->error());
        }
    }
    if (corrupt > 0) {
        std::lock_guard lock(mu_);
        counters_.corrupt_rows += corrupt;
    }
    return page;
}

std::optional<StoredEvent> EventStore::find(const std::string& id) const {
    std::lock_guard lock(read_mu_);
    Bound b(reader_->find.get());
    b.text(1, id);
    if (b.step() != SQLITE_ROW) return std::nullopt;
    return read_row(b.get(), path_);
}

std::optional<std::vector<std::uint8_t>> EventStore::thumbnail(const std::string& id) const {
    std::lock_guard lock(read_mu_);
    Bound b(reader_->thumb_get.get());
    b.text(1, id);
    if (b.step() != SQLITE_ROW) return std::nullopt;
    const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(b.get(), 0));
    const int n = sqlite3_column_bytes(b.get(), 0);
    if (!p || n <= 0) return std::nullopt;
    return std::vector<std::uint8_t>(p, p + n);
}

std::uint64_t EventStore::size_bytes() const {
    std::lock_guard lock(read_mu_);
    return reader_->used_bytes();
}

EventStoreCounters EventStore::counters() const {
    std::lock_guard lock(mu_);
    EventStoreCounters c = counters_;
    c.queued = queue_.size();
    return c;
}

}  // namespace vvr::server
