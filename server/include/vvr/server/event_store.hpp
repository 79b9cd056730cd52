#pragma once

// The daemon's event history: one SQLite file, DIR/events.sqlite (WAL mode),
// with a row per event (an event opens, is updated and closes: one row,
// upserted by its id) and its thumbnail as JPEG. Kept across restarts; old
// events are deleted at open and every retention interval (README "Events:
// storage, API and MQTT").
//
// Times: an event's time `t` is its wall_start (Unix seconds) when the source
// is live and its media start_s otherwise (files and scenes have no wall
// time). Queries filter and order by it, newest first.
//
// Queue: put() never blocks. Up to `queue` updates wait with their
// thumbnails; beyond that an update waits without its thumbnail (counted as
// a dropped thumbnail), up to kRecordFactor x `queue` updates; beyond that an
// update is folded into a waiting one of the same event (the store only
// keeps an event's newest state), or else dropped and counted.
//
// Threads: put() and the queries from any thread; writes on the store's own
// thread (which encodes the thumbnails); queries on a second connection under
// their own lock, so that a slow write never holds up a read for long (WAL).

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"
#include "vvr/pipeline/analysis/event.hpp"

struct sqlite3;
struct sqlite3_stmt;

namespace vvr::server {

// $XDG_STATE_HOME/vvr, else $HOME/.local/state/vvr (else ./vvr-state).
std::string default_event_dir();

struct EventQuery {
    std::optional<std::string> source;
    std::optional<double> since;  // t >= since
    std::optional<double> until;  // t <= until
    std::optional<pipeline::EventType> type;
    int limit = 100;                    // [1, kMaxLimit]
    std::optional<std::string> before;  // a cursor from an earlier page's `next`

    static constexpr int kMaxLimit = 500;
};

struct StoredEvent {
    pipeline::Event event;
    pipeline::EventPhase phase = pipeline::EventPhase::opened;  // the newest update's
    bool thumbnail = false;
};

struct EventPage {
    std::vector<StoredEvent> events;  // newest first
    std::optional<std::string> next;  // the cursor for the next (older) page; none at the end
};

struct EventStoreCounters {
    std::uint64_t updates = 0;             // put() calls
    std::uint64_t written = 0;             // updates written to the file
    std::uint64_t thumbnails_dropped = 0;  // the queue was full: the record kept without it
    std::uint64_t events_dropped = 0;      // not even the record could wait
    std::uint64_t write_errors = 0;        // failed writes (disk full, ...)
    std::uint64_t corrupt_rows = 0;        // rows skipped by queries as unreadable
    std::uint64_t retention_deleted = 0;   // events deleted by age or size
    std::size_t queued = 0;                // waiting now
};

// A cursor is "<t>:<seq>" (t as %.17g); true and the parts if `text` is one.
bool parse_event_cursor(const std::string& text, double* t, std::int64_t* seq);

class EventStore {
  public:
    static constexpr int kRecordFactor = 4;

    struct Options {
        config::EventStoreSettings settings;
        double retention_interval_s = 600.0;
        int jpeg_quality = 80;
    };

    // Creates the folder and the file if needed, applies retention once and
    // starts the writer. An error names the folder or file and why.
    static Result<std::unique_ptr<EventStore>> open(const Options& options);
    ~EventStore();  // writes what is queued, then closes

    EventStore(const EventStore&) = delete;
    EventStore& operator=(const EventStore&) = delete;

    // Any thread; never blocks on the file.
    void put(const pipeline::EventUpdate& update);
    // Waits until every update put before it is written (or dropped).
    void flush();

    Result<EventPage> query(const EventQuery& q) const;
    std::optional<StoredEvent> find(const std::string& id) const;
    // The JPEG bytes; none when the event has no thumbnail (or is unknown).
    std::optional<std::vector<std::uint8_t>> thumbnail(const std::string& id) const;
    // Bytes of the file's pages in use.
    std::uint64_t size_bytes() const;

    EventStoreCounters counters() const;
    const std::string& path() const { return path_; }

    struct Db;

  private:
    explicit EventStore(const Options& options);
    void run();
    void write_batch(std::deque<pipeline::EventUpdate>& batch);
    void apply_retention();

    Options options_;
    std::string path_;
    std::unique_ptr<Db> writer_;  // the writer thread's (and open()'s)
    std::unique_ptr<Db> reader_;  // guarded by read_mu_
    mutable std::mutex read_mu_;

    mutable std::mutex mu_;
    std::condition_variable wake_;             // the writer: work or stop
    std::condition_variable written_;          // flush(): a batch is done
    std::deque<pipeline::EventUpdate> queue_;  // guarded by mu_
    std::uint64_t put_seq_ = 0;                // guarded by mu_: updates accepted or dropped
    std::uint64_t done_seq_ = 0;               // guarded by mu_: of those, written or dropped
    bool stop_ = false;                        // guarded by mu_
    mutable EventStoreCounters counters_;      // guarded by mu_ (queries count corrupt rows)
    std::thread thread_;
};

}  // namespace vvr::server
