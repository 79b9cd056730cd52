// The daemon's events over MQTT: vvrd configured with /events/mqtt against a
// real mosquitto broker on loopback (started and stopped by the test), a
// subscriber that sees what an automation tool would.

#include <algorithm>
#include <map>
#include <string>

#include "mqtt_broker.hpp"
#include "vvrd_fixture.hpp"

namespace {

using namespace vvr::test::vvrd;
using vvr::test::Received;

// The fall scene: the figure enters at 2.1 s (told 0.6 s later) and falls at 5.9 s.
TEST_F(Vvrd, EventsTrackCountsAndAvailabilityReachTheBroker) {
    vvr::test::Broker broker;
    ASSERT_TRUE(broker.start());
    vvr::test::Subscriber sub(broker.port(), "vvrd-e2e-sub", false, "vvre2e/#");
    ASSERT_TRUE(sub.wait_subscribed());
    json config = json::parse(kConfig);
    config["sources"] = json::array({{{"id", "fall"}, {"input", "synthetic:fall"}}});
    config["events"]["mqtt"] = {
        {"host", "127.0.0.1"}, {"port", broker.port()}, {"topic_prefix", "vvre2e"}};
    std::ofstream(path("vvrd.json")) << config.dump();
    ASSERT_NE(start(), 0);

    const auto has = [&](const std::function<bool(const Received&)>& want) {
        const auto got = sub.got();
        return std::any_of(got.begin(), got.end(), want);
    };
    const auto on = [](const std::string& topic) {
        return [topic](const Received& r) { return r.topic == topic; };
    };
    // Online, retained, as the daemon connects.
    ASSERT_TRUE(vvr::test::eventually(
        [&] {
            return has([](const Received& r) {
                return r.topic == "vvre2e/availability" && r.payload == "online";
            });
        },
        scaled(20s)));
    // The fall, on the all-events topic and the source's own one.
    ASSERT_TRUE(vvr::test::eventually([&] { return has(on("vvre2e/fall/fell")); }, scaled(40s)))
        << "no fell event; topics seen: " << [&] {
               std::string t;
               for (const auto& r : sub.got()) t += r.topic + " ";
               return t;
           }();
    std::map<std::string, std::map<std::string, int>> told;  // id -> phase -> times
    for (const Received& r : sub.on("vvre2e/events")) {
        const json j = json::parse(r.payload);
        EXPECT_EQ(j["source"], "fall") << r.payload;
        ++told[j["id"].get<std::string>()][j["phase"].get<std::string>()];
    }
    bool entered = false;
    bool fell = false;
    for (const Received& r : sub.on("vvre2e/fall/entered")) {
        const json j = json::parse(r.payload);
        EXPECT_EQ(j["type"], "entered");
        EXPECT_NEAR(j["start_s"].get<double>(), 2.12, 1.0);
        entered = true;
    }
    for (const Received& r : sub.on("vvre2e/fall/fell")) {
        const json j = json::parse(r.payload);
        EXPECT_NEAR(j["start_s"].get<double>(), 5.92, 1.0);
        EXPECT_EQ(j["bbox"].size(), 4u);
        fell = true;
    }
    EXPECT_TRUE(entered);
    EXPECT_TRUE(fell);
    // Each event once per phase (QoS 1 may repeat only across reconnects; none here).
    for (const auto& [id, phases] : told) {
        for (const auto& [phase, n] : phases) {
            if (phase != "updated") {
                EXPECT_EQ(n, 1) << id << " " << phase;
            }
        }
        EXPECT_EQ(phases.count("opened"), 1u) << id;
    }
    // The retained state counted the figure while it was in view.
    const auto states = sub.on("vvre2e/fall/state");
    ASSERT_FALSE(states.empty());
    EXPECT_TRUE(std::any_of(states.begin(), states.end(), [](const Received& r) {
        return json::parse(r.payload).value("moving", 0) >= 1;
    }));

    // Stopped, the daemon says it is offline (its clean disconnect, retained).
    expect_stops_within(10s);
    EXPECT_TRUE(vvr::test::eventually(
        [&] {
            const auto a = sub.on("vvre2e/availability");
            return !a.empty() && a.back().payload == "offline";
        },
        scaled(10s)));
}

}  // namespace
