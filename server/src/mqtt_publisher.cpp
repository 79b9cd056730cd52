#include "vvr/server/mqtt_publisher.hpp"

#include <mosquitto.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <mutex>
#include <nlohmann/json.hpp>

namespace vvr::server {

namespace {

void lib_init() {
    static std::once_flag once;
    std::call_once(once, [] { mosquitto_lib_init(); });
}

MqttPublisher* self_of(void* obj) { return static_cast<MqttPublisher*>(obj); }

std::string default_client_id() {
    char host[256] = {};
    if (gethostname(host, sizeof host - 1) != 0 || host[0] == '\0') return "vvr";
    return std::string("vvr-") + host;
}

}  // namespace

void MqttPublisher::MosqDeleter::operator()(mosquitto* m) const noexcept { mosquitto_destroy(m); }

MqttPublisher::MqttPublisher(const Options& options)
    : options_(options),
      client_id_(options.settings.client_id.empty() ? default_client_id()
                                                    : options.settings.client_id),
      availability_(options.settings.topic_prefix + "/availability") {}

Result<std::unique_ptr<MqttPublisher>> MqttPublisher::start(const Options& options) {
    lib_init();
    const config::MqttSettings& s = options.settings;
    std::unique_ptr<MqttPublisher> p(new MqttPublisher(options));
    p->mosq_.reset(mosquitto_new(p->client_id_.c_str(), true, p.get()));
    if (!p->mosq_) return runtime_error("MQTT: cannot create a client (out of memory)");
    mosquitto* m = p->mosq_.get();
    auto fail = [](const std::string& key, int rc) {
        return usage_error(key + ": " + mosquitto_strerror(rc));
    };
    mosquitto_int_option(m, MOSQ_OPT_PROTOCOL_VERSION, MQTT_PROTOCOL_V311);
    if (!s.username.empty()) {
        const int rc = mosquitto_username_pw_set(
            m, s.username.c_str(), options.password.empty() ? nullptr : options.password.c_str());
        if (rc != MOSQ_ERR_SUCCESS) return fail("/events/mqtt/username", rc);
    }
    if (s.tls) {
        const int rc = mosquitto_tls_set(m, s.ca_file.empty() ? nullptr : s.ca_file.c_str(),
                                         s.ca_file.empty() ? "/etc/ssl/certs" : nullptr, nullptr,
                                         nullptr, nullptr);
        if (rc != MOSQ_ERR_SUCCESS)
            return fail(s.ca_file.empty() ? "/events/mqtt/tls" : "/events/mqtt/ca_file", rc);
    }
    const std::string offline = "offline";
    if (const int rc = mosquitto_will_set(
            m, p->availability_.c_str(), static_cast<int>(offline.size()), offline.data(), 1, true);
        rc != MOSQ_ERR_SUCCESS) {
        return fail("/events/mqtt/topic_prefix", rc);
    }
    mosquitto_reconnect_delay_set(m, options.reconnect_min_s, options.reconnect_max_s, true);
    mosquitto_connect_callback_set(
        m, [](mosquitto*, void* obj, int rc) { self_of(obj)->on_connect(rc); });
    mosquitto_disconnect_callback_set(
        m, [](mosquitto*, void* obj, int rc) { self_of(obj)->on_disconnect(rc); });
    mosquitto_publish_callback_set(
        m, [](mosquitto*, void* obj, int mid) { self_of(obj)->on_publish(mid); });
    // A broker that is away now is no error: the loop reconnects.
    const int rc = mosquitto_connect_async(m, s.host.c_str(), s.port, options.keepalive_s);
    if (rc != MOSQ_ERR_SUCCESS) {
        spdlog::warn("MQTT {}:{}: {} (will retry)", s.host, s.port,
                     rc == MOSQ_ERR_ERRNO ? std::strerror(errno) : mosquitto_strerror(rc));
    }
    if (const int lrc = mosquitto_loop_start(m); lrc != MOSQ_ERR_SUCCESS)
        return runtime_error(std::string("MQTT: cannot start its thread: ") +
                             mosquitto_strerror(lrc));
    p->sender_ = std::thread([raw = p.get()] { raw->run(); });
    return p;
}

MqttPublisher::~MqttPublisher() {
    {
        std::lock_guard lock(mu_);
        stop_ = true;
    }
    wake_.notify_all();
    if (sender_.joinable()) sender_.join();
    if (!mosq_) return;
    mosquitto* m = mosq_.get();
    bool was_connected = false;
    {
        std::lock_guard lock(mu_);
        was_connected = connected_;
    }
    if (was_connected) {
        // A clean stop says so itself: the broker sends no will after a DISCONNECT.
        const std::string offline = "offline";
        int mid = 0;
        {
            std::lock_guard lock(mu_);
            ++counters_.in_flight;
        }
        if (mosquitto_publish(m, &mid, availability_.c_str(), static_cast<int>(offline.size()),
                              offline.data(), 1, true) != MOSQ_ERR_SUCCESS) {
            std::lock_guard lock(mu_);
            --counters_.in_flight;
        }
        std::unique_lock lock(mu_);
        wake_.wait_for(lock, std::chrono::seconds(1),
                       [&] { return counters_.in_flight == 0 || !connected_; });
    }
    mosquitto_disconnect(m);
    mosquitto_loop_stop(m, !was_connected);
}

void MqttPublisher::enqueue(Message m) {
    ++counters_.queued_total;
    if (queue_.size() >= static_cast<std::size_t>(std::max(1, options_.settings.queue))) {
        queue_.pop_front();
        ++counters_.dropped;
    }
    queue_.push_back(std::move(m));
}

void MqttPublisher::publish(const pipeline::EventUpdate& update) {
    nlohmann::json j = pipeline::to_json(update.event);
    j["phase"] = pipeline::to_string(update.phase);
    std::string payload = j.dump();
    const std::string& prefix = options_.settings.topic_prefix;
    {
        std::lock_guard lock(mu_);
        enqueue({prefix + "/events", payload, false});
        enqueue({prefix + "/" + update.event.source + "/" + pipeline::to_string(update.event.type),
                 std::move(payload), false});
    }
    wake_.notify_all();
}

void MqttPublisher::set_track_counts(const std::string& source,
                                     const pipeline::TrackCounts& counts) {
    {
        std::lock_guard lock(mu_);
        auto it = counts_.find(source);
        if (it != counts_.end() && it->second == counts) return;
        counts_[source] = counts;
        const nlohmann::json j = {{"moving", counts.moving}, {"stationary", counts.stationary}};
        enqueue({options_.settings.topic_prefix + "/" + source + "/state", j.dump(), true});
    }
    wake_.notify_all();
}

MqttCounters MqttPublisher::counters() const {
    std::lock_guard lock(mu_);
    MqttCounters c = counters_;
    c.waiting = queue_.size();
    c.connected = connected_;
    return c;
}

void MqttPublisher::on_connect(int rc) {
    if (rc != 0) {
        spdlog::warn("MQTT {}:{}: refused: {}", options_.settings.host, options_.settings.port,
                     mosquitto_connack_string(rc));
        return;
    }
    {
        std::lock_guard lock(mu_);
        connected_ = true;
        announce_ = true;
        ++counters_.connects;
        // Every retained state again: a broker that restarted without its
        // store has lost them.
        for (const auto& [source, counts] : counts_) {
            const nlohmann::json j = {{"moving", counts.moving}, {"stationary", counts.stationary}};
            const std::string topic = options_.settings.topic_prefix + "/" + source + "/state";
            bool queued = false;
            for (const auto& m : queue_) queued = queued || m.topic == topic;
            if (!queued) enqueue({topic, j.dump(), true});
        }
    }
    spdlog::info("MQTT {}:{}: connected as {}", options_.settings.host, options_.settings.port,
                 client_id_);
    wake_.notify_all();
}

void MqttPublisher::on_disconnect(int rc) {
    bool was = false;
    {
        std::lock_guard lock(mu_);
        was = connected_;
        connected_ = false;
    }
    if (was && rc != 0) {
        spdlog::warn("MQTT {}:{}: connection lost (will reconnect)", options_.settings.host,
                     options_.settings.port);
    }
    wake_.notify_all();
}

void MqttPublisher::on_publish(int) {
    {
        std::lock_guard lock(mu_);
        if (counters_.in_flight > 0) --counters_.in_flight;
        ++counters_.sent;
    }
    wake_.notify_all();
}

void MqttPublisher::run() {
    std::unique_lock lock(mu_);
    while (true) {
        wake_.wait(lock, [&] {
            return stop_ || (connected_ &&
                             (announce_ || (!queue_.empty() && counters_.in_flight < kWindow)));
        });
        if (stop_) return;
        Message m;
        const bool announcing = announce_;
        if (announcing) {
            announce_ = false;
            m = {availability_, "online", true};
        } else {
            m = std::move(queue_.front());
            queue_.pop_front();
        }
        ++counters_.in_flight;
        // Outside our lock: libmosquitto calls on_publish with its own locks held.
        lock.unlock();
        const int rc =
            mosquitto_publish(mosq_.get(), nullptr, m.topic.c_str(),
                              static_cast<int>(m.payload.size()), m.payload.data(), 1, m.retain);
        lock.lock();
        if (rc != MOSQ_ERR_SUCCESS) {
            // Not handed over (the connection went meanwhile): it waits again.
            if (rc != MOSQ_ERR_NO_CONN) {
                spdlog::warn("MQTT: publishing to {}: {}", m.topic, mosquitto_strerror(rc));
                connected_ = false;  // until the next connect: no busy loop
            }
            --counters_.in_flight;
            if (announcing) {
                announce_ = true;
            } else {
                queue_.push_front(std::move(m));
            }
        }
    }
}

}  // namespace vvr::server
