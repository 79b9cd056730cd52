#pragma once

// Where the daemon's events go (README "Events: storage, API and MQTT"): the
// store (always), the MQTT publisher (with /events/mqtt/host set) and the
// counters of /metrics. The daemon owns one; each source's pipeline feeds it
// from its event thread.
//
// Threads: publish() and set_track_counts() from any thread, never blocking
// (the store and the publisher queue); the queries from the HTTP thread.

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"
#include "vvr/pipeline/analysis/event.hpp"
#include "vvr/server/event_store.hpp"
#include "vvr/server/mqtt_publisher.hpp"

namespace vvr::server {

// GET /api/events' parameters from `arg` (the query's value of a name, or
// none): source, since, until (seconds, as event_store.hpp's "Times"), type,
// limit ([1, 500], default 100), before (a cursor). An error names the
// parameter and what it must be.
Result<EventQuery> parse_event_query(
    const std::function<std::optional<std::string>(const char* name)>& arg);

// Where GET /api/events/ID/thumbnail.jpg serves an event's thumbnail.
std::string thumbnail_url(const std::string& event_id);

// {"events": [event JSON + "phase" + "thumbnail" (its URL or null)], "next": cursor|null}
std::string events_json(const EventPage& page);

class EventHub {
  public:
    // Opens the store (an error names /events/store/dir) and, with a host,
    // starts the publisher; `mqtt_password` as load_mqtt_password read it.
    static Result<std::unique_ptr<EventHub>> start(const config::EventSettings& settings,
                                                   const std::string& mqtt_password = {});

    void publish(const pipeline::EventUpdate& update);
    void set_track_counts(const std::string& source, const pipeline::TrackCounts& counts);

    EventStore& store() { return *store_; }
    const EventStore& store() const { return *store_; }
    const MqttPublisher* mqtt() const { return mqtt_.get(); }

    // The WebSocket's event messages ({"type": "event", "phase", "event"}) of
    // the newest updates of each source, numbered across sources from 1:
    // those of `source` after `after`, which moves on to the newest number.
    std::uint64_t event_seq() const;
    std::vector<std::string> event_messages(const std::string& source, std::uint64_t& after) const;

    // What the wall shows of a source's events since the daemon started:
    // {TYPE: {"count", "open", "newest": event JSON + "thumbnail" (URL|null)}}.
    nlohmann::json summary(const std::string& source) const;
    // Opened events per (source, type).
    std::map<std::pair<std::string, std::string>, std::uint64_t> opened() const;
    // The hub's part of /metrics (Prometheus text).
    std::string prometheus_text() const;

  private:
    EventHub() = default;

    std::unique_ptr<EventStore> store_;
    std::unique_ptr<MqttPublisher> mqtt_;
    mutable std::mutex mu_;
    std::map<std::pair<std::string, std::string>, std::uint64_t> opened_;  // guarded by mu_
    struct TypeSummary {
        std::uint64_t count = 0;
        std::set<std::string> open;  // ids
        pipeline::Event newest;      // by start
    };
    std::map<std::pair<std::string, std::string>, TypeSummary> summaries_;  // guarded by mu_
    static constexpr std::size_t kRecent = 256;  // messages kept per source for the WebSockets
    std::uint64_t seq_ = 0;                      // guarded by mu_
    std::map<std::string, std::deque<std::pair<std::uint64_t, std::string>>>
        recent_;  // guarded by mu_
};

}  // namespace vvr::server
