#include "vvr/server/event_hub.hpp"

#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>

#include "vvr/config/daemon.hpp"

namespace vvr::server {

namespace {

std::optional<double> parse_seconds(const std::string& s) {
    if (s.empty() || s.size() > 40) return std::nullopt;
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (end != s.c_str() + s.size() || !std::isfinite(v)) return std::nullopt;
    return v;
}

// A label value in the Prometheus text format.
std::string label(const std::string& v) {
    std::string out;
    for (char c : v) {
        if (c == '\\' || c == '"') out += '\\';
        if (c == '\n') {
            out += "\\n";
            continue;
        }
        out += c;
    }
    return out;
}

}  // namespace

Result<EventQuery> parse_event_query(
    const std::function<std::optional<std::string>(const char* name)>& arg) {
    EventQuery q;
    if (auto v = arg("source")) {
        if (!config::valid_source_id(*v))
            return usage_error("source: must be a source id, got \"" + v->substr(0, 40) + "\"");
        q.source = *v;
    }
    for (const auto& [name, out] : {std::pair{"since", &q.since}, std::pair{"until", &q.until}}) {
        if (auto v = arg(name)) {
            *out = parse_seconds(*v);
            if (!*out)
                return usage_error(std::string(name) +
                                   ": must be a time in seconds (Unix seconds for live sources, "
                                   "media seconds for files), got \"" +
                                   v->substr(0, 40) + "\"");
        }
    }
    if (q.since && q.until && *q.since > *q.until)
        return usage_error("until: must not be before since");
    if (auto v = arg("type")) {
        q.type = pipeline::parse_event_type(*v);
        if (!q.type) {
            std::string names;
            for (const auto t : pipeline::kEventTypes)
                names += (names.empty() ? "" : ", ") + std::string(pipeline::to_string(t));
            return usage_error("type: must be one of " + names + ", got \"" + v->substr(0, 40) +
                               "\"");
        }
    }
    if (auto v = arg("limit")) {
        char* end = nullptr;
        const long n = std::strtol(v->c_str(), &end, 10);
        if (v->empty() || end != v->c_str() + v->size() || n < 1 || n > EventQuery::kMaxLimit)
            return usage_error("limit: must be an integer in [1, " +
                               std::to_string(EventQuery::kMaxLimit) + "], got \"" +
                               v->substr(0, 40) + "\"");
        q.limit = static_cast<int>(n);
    }
    if (auto v = arg("before")) {
        double t = 0.0;
        std::int64_t seq = 0;
        if (!parse_event_cursor(*v, &t, &seq))
            return usage_error("before: must be the \"next\" of an earlier page, got \"" +
                               v->substr(0, 40) + "\"");
        q.before = *v;
    }
    return q;
}

std::string thumbnail_url(const std::string& event_id) {
    return "/api/events/" + event_id + "/thumbnail.jpg";
}

std::string events_json(const EventPage& page) {
    nlohmann::json events = nlohmann::json::array();
    for (const auto& s : page.events) {
        nlohmann::json j = pipeline::to_json(s.event);
        j["phase"] = pipeline::to_string(s.phase);
        j["thumbnail"] =
            s.thumbnail ? nlohmann::json(thumbnail_url(s.event.id)) : nlohmann::json(nullptr);
        events.push_back(std::move(j));
    }
    const nlohmann::json out = {
        {"events", std::move(events)},
        {"next", page.next ? nlohmann::json(*page.next) : nlohmann::json(nullptr)}};
    return out.dump(2) + "\n";
}

Result<std::unique_ptr<EventHub>> EventHub::start(const config::EventSettings& settings,
                                                  const std::string& mqtt_password) {
    std::unique_ptr<EventHub> hub(new EventHub());
    EventStore::Options so;
    so.settings = settings.store;
    auto store = EventStore::open(so);
    if (!store) return store.error();
    hub->store_ = std::move(store).value();
    if (!settings.mqtt.host.empty()) {
        MqttPublisher::Options mo;
        mo.settings = settings.mqtt;
        mo.password = mqtt_password;
        auto mqtt = MqttPublisher::start(mo);
        if (!mqtt) return mqtt.error();
        hub->mqtt_ = std::move(mqtt).value();
    }
    return hub;
}

void EventHub::publish(const pipeline::EventUpdate& update) {
    std::string message = nlohmann::json{{"type", "event"},
                                         {"phase", pipeline::to_string(update.phase)},
                                         {"event", pipeline::to_json(update.event)}}
                              .dump();
    {
        std::lock_guard lock(mu_);
        const std::pair key{update.event.source,
                            std::string(pipeline::to_string(update.event.type))};
        TypeSummary& sum = summaries_[key];
        if (update.phase == pipeline::EventPhase::opened) {
            ++opened_[key];
            ++sum.count;
        }
        if (update.event.open()) {
            sum.open.insert(update.event.id);
        } else {
            sum.open.erase(update.event.id);
        }
        if (sum.newest.id.empty() || sum.newest.id == update.event.id ||
            update.event.start_s >= sum.newest.start_s) {
            sum.newest = update.event;
        }
        auto& recent = recent_[update.event.source];
        recent.emplace_back(++seq_, std::move(message));
        while (recent.size() > kRecent) recent.pop_front();
    }
    store_->put(update);
    if (mqtt_) mqtt_->publish(update);
}

void EventHub::set_track_counts(const std::string& source, const pipeline::TrackCounts& counts) {
    if (mqtt_) mqtt_->set_track_counts(source, counts);
}

nlohmann::json EventHub::summary(const std::string& source) const {
    nlohmann::json out = nlohmann::json::object();
    std::lock_guard lock(mu_);
    for (auto it = summaries_.lower_bound({source, ""});
         it != summaries_.end() && it->first.first == source; ++it) {
        const TypeSummary& sum = it->second;
        nlohmann::json newest = pipeline::to_json(sum.newest);
        newest["thumbnail"] = sum.newest.type == pipeline::EventType::scene_empty
                                  ? nlohmann::json(nullptr)
                                  : nlohmann::json(thumbnail_url(sum.newest.id));
        out[it->first.second] = {
            {"count", sum.count}, {"open", sum.open.size()}, {"newest", std::move(newest)}};
    }
    return out;
}

std::uint64_t EventHub::event_seq() const {
    std::lock_guard lock(mu_);
    return seq_;
}

std::vector<std::string> EventHub::event_messages(const std::string& source,
                                                  std::uint64_t& after) const {
    std::vector<std::string> out;
    std::lock_guard lock(mu_);
    if (auto it = recent_.find(source); it != recent_.end()) {
        for (const auto& [seq, text] : it->second) {
            if (seq > after) out.push_back(text);
        }
    }
    after = seq_;
    return out;
}

std::map<std::pair<std::string, std::string>, std::uint64_t> EventHub::opened() const {
    std::lock_guard lock(mu_);
    return opened_;
}

std::string EventHub::prometheus_text() const {
    std::string out =
        "# HELP vvr_events_total Events opened, per source and type.\n"
        "# TYPE vvr_events_total counter\n";
    for (const auto& [key, n] : opened()) {
        out += "vvr_events_total{source=\"" + label(key.first) + "\",type=\"" + label(key.second) +
               "\"} " + std::to_string(n) + "\n";
    }
    auto single = [&](const char* name, const char* type, const char* help, std::uint64_t v) {
        out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n" +
               name + " " + std::to_string(v) + "\n";
    };
    const EventStoreCounters s = store_->counters();
    single("vvr_event_thumbnails_dropped_total", "counter",
           "Event thumbnails not stored because the store's queue was full.", s.thumbnails_dropped);
    single("vvr_events_dropped_total", "counter",
           "Event updates not stored because even the records could not wait.", s.events_dropped);
    single("vvr_event_write_errors_total", "counter", "Event updates the store failed to write.",
           s.write_errors);
    if (mqtt_) {
        const MqttCounters m = mqtt_->counters();
        single("vvr_mqtt_messages_sent_total", "counter", "MQTT messages the broker acknowledged.",
               m.sent);
        single("vvr_mqtt_messages_dropped_total", "counter",
               "MQTT messages dropped (the oldest) while the broker was away.", m.dropped);
        single("vvr_mqtt_connected", "gauge", "1 while connected to the MQTT broker.",
               m.connected ? 1 : 0);
    }
    return out;
}

}  // namespace vvr::server
