#pragma once

// Events to an MQTT broker (libmosquitto), in the style Home Assistant and
// Frigate users know (README "Events: storage, API and MQTT"):
//   PREFIX/events               every update: the event's JSON plus "phase" (QoS 1)
//   PREFIX/SOURCE/TYPE          the same, per source and event type (QoS 1)
//   PREFIX/SOURCE/state         {"moving": n, "stationary": n}, retained, on change
//   PREFIX/availability         "online" (retained) once connected; "offline" as
//                               the last will and at a clean stop
//
// Delivery: messages wait in our own bounded queue (/events/mqtt/queue, the
// oldest dropped and counted beyond it) and are handed to libmosquitto only
// while connected, at most kWindow unacknowledged at once. A message that
// waited while the broker was away is sent once, after the reconnect. One
// handed over just before the connection drops is resent by libmosquitto
// after the reconnect (QoS 1, at least once): it may arrive twice if the
// broker had taken it but its acknowledgement was lost.
//
// Threads: publish() and set_track_counts() from any thread, never blocking;
// libmosquitto's network loop on its own thread (mosquitto_loop_start,
// reconnecting with exponential backoff); our sender thread hands messages
// over.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"
#include "vvr/pipeline/analysis/event.hpp"

struct mosquitto;

namespace vvr::server {

struct MqttCounters {
    std::uint64_t queued_total = 0;  // messages accepted
    std::uint64_t sent = 0;          // handed to the broker and acknowledged
    std::uint64_t dropped = 0;       // the oldest, beyond the queue
    std::uint64_t connects = 0;      // successful connections (1 + reconnects)
    std::size_t waiting = 0;         // in our queue now
    std::size_t in_flight = 0;       // handed over, not yet acknowledged
    bool connected = false;
};

class MqttPublisher {
  public:
    static constexpr int kWindow = 32;

    struct Options {
        config::MqttSettings settings;
        std::string password;  // from password_file (load_mqtt_password)
        int keepalive_s = 30;
        unsigned reconnect_min_s = 1;  // backoff: doubling up to reconnect_max_s
        unsigned reconnect_max_s = 30;
    };

    // Starts connecting (the broker may be away now: it is retried). An
    // error for settings libmosquitto refuses (TLS files, ...).
    static Result<std::unique_ptr<MqttPublisher>> start(const Options& options);
    // Publishes "offline", waits up to a second for what is in flight, disconnects.
    ~MqttPublisher();

    MqttPublisher(const MqttPublisher&) = delete;
    MqttPublisher& operator=(const MqttPublisher&) = delete;

    void publish(const pipeline::EventUpdate& update);
    // The retained state of `source`, published when it differs from the last.
    void set_track_counts(const std::string& source, const pipeline::TrackCounts& counts);

    MqttCounters counters() const;
    const std::string& client_id() const { return client_id_; }

    // libmosquitto's callbacks (its loop thread).
    void on_connect(int rc);
    void on_disconnect(int rc);
    void on_publish(int mid);

  private:
    struct Message {
        std::string topic;
        std::string payload;
        bool retain = false;
    };

    explicit MqttPublisher(const Options& options);
    void enqueue(Message m);  // mu_ held
    void run();

    Options options_;
    std::string client_id_;
    std::string availability_;
    struct MosqDeleter {
        void operator()(mosquitto* m) const noexcept;
    };
    std::unique_ptr<mosquitto, MosqDeleter> mosq_;

    mutable std::mutex mu_;
    std::condition_variable wake_;
    std::deque<Message> queue_;                            // guarded by mu_
    std::map<std::string, pipeline::TrackCounts> counts_;  // guarded by mu_: last published
    std::map<int, bool> in_flight_;                        // guarded by mu_: mid -> retained
    bool connected_ = false;                               // guarded by mu_
    bool announce_ = false;                                // guarded by mu_: "online" is due
    bool stop_ = false;                                    // guarded by mu_
    MqttCounters counters_;                                // guarded by mu_
    std::thread sender_;
};

}  // namespace vvr::server
