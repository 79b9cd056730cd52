// The MQTT publisher (mqtt_publisher.hpp) against a real broker: Debian's
// mosquitto on a free loopback port, started and stopped by each test.

#include <gtest/gtest.h>
#include <mosquitto.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "mqtt_broker.hpp"
#include "test_events.hpp"
#include "vvr/server/mqtt_publisher.hpp"

namespace vvr::server {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using nlohmann::json;
using pipeline::Event;
using pipeline::EventPhase;
using pipeline::EventType;
using vvr::test::Broker;
using vvr::test::eventually;
using vvr::test::make_event;
using vvr::test::Received;
using vvr::test::Subscriber;

std::unique_ptr<MqttPublisher> start_publisher(int port, int queue = 1000) {
    MqttPublisher::Options o;
    o.settings.host = "127.0.0.1";
    o.settings.port = port;
    o.settings.topic_prefix = "vvrtest";
    o.settings.client_id = "vvr-test-" + std::to_string(::getpid());
    o.settings.queue = queue;
    o.reconnect_min_s = 1;
    o.reconnect_max_s = 1;
    auto p = MqttPublisher::start(o);
    EXPECT_TRUE(p.ok()) << (p.ok() ? "" : p.error().message);
    return p.ok() ? std::move(p).value() : nullptr;
}

std::string payload_of(const Event& e, EventPhase phase) {
    json j = pipeline::to_json(e);
    j["phase"] = pipeline::to_string(phase);
    return j.dump();
}

TEST(MqttPublisher, EveryUpdateArrivesOnceOnItsTopics) {
    Broker broker;
    ASSERT_TRUE(broker.start());
    Subscriber sub(broker.port(), "vvr-test-sub", false);
    ASSERT_TRUE(sub.wait_subscribed());
    auto pub = start_publisher(broker.port());
    ASSERT_TRUE(pub);
    ASSERT_TRUE(eventually([&] { return !sub.on("vvrtest/availability").empty(); }));
    EXPECT_EQ(sub.on("vvrtest/availability").back().payload, "online");

    Event a = make_event("gate", 1);
    Event b = make_event("gate", 2, EventType::stopped);
    pub->publish({EventPhase::opened, a, cv::Mat()});
    pub->publish({EventPhase::opened, b, cv::Mat()});
    a.end_s = 3.0;
    pub->publish({EventPhase::closed, a, cv::Mat()});
    pub->set_track_counts("gate", {2, 0});
    pub->set_track_counts("gate", {2, 0});  // no change: not sent again
    pub->set_track_counts("gate", {1, 1});
    ASSERT_TRUE(eventually([&] { return sub.on("vvrtest/gate/state").size() >= 2; }));
    ASSERT_TRUE(eventually([&] { return sub.on("vvrtest/events").size() >= 3; }));
    ASSERT_TRUE(eventually([&] { return pub->counters().in_flight == 0; }));

    const auto all = sub.on("vvrtest/events");
    ASSERT_EQ(all.size(), 3u);
    EXPECT_EQ(all[0].payload, payload_of(make_event("gate", 1), EventPhase::opened));
    EXPECT_EQ(all[1].payload, payload_of(b, EventPhase::opened));
    EXPECT_EQ(all[2].payload, payload_of(a, EventPhase::closed));
    EXPECT_EQ(json::parse(all[2].payload)["phase"], "closed");
    const auto entered = sub.on("vvrtest/gate/entered");
    ASSERT_EQ(entered.size(), 2u);
    EXPECT_EQ(entered[1].payload, all[2].payload);
    ASSERT_EQ(sub.on("vvrtest/gate/stopped").size(), 1u);
    const auto state = sub.on("vvrtest/gate/state");
    ASSERT_EQ(state.size(), 2u);
    EXPECT_EQ(json::parse(state[0].payload), json({{"moving", 2}, {"stationary", 0}}));
    EXPECT_EQ(json::parse(state[1].payload), json({{"moving", 1}, {"stationary", 1}}));

    // A newcomer gets the retained state and availability.
    Subscriber late(broker.port(), "vvr-test-late", false);
    ASSERT_TRUE(eventually([&] {
        return !late.on("vvrtest/gate/state").empty() && !late.on("vvrtest/availability").empty();
    }));
    EXPECT_TRUE(late.on("vvrtest/gate/state")[0].retain);
    EXPECT_EQ(json::parse(late.on("vvrtest/gate/state")[0].payload)["stationary"], 1);
    EXPECT_EQ(late.on("vvrtest/availability")[0].payload, "online");
    EXPECT_TRUE(late.on("vvrtest/events").empty());  // events are not retained

    // A clean stop says offline.
    pub.reset();
    ASSERT_TRUE(eventually([&] {
        const auto av = sub.on("vvrtest/availability");
        return !av.empty() && av.back().payload == "offline";
    }));
}

TEST(MqttPublisher, WhatWaitedWhileTheBrokerWasAwayArrivesOnceAfterItsReturn) {
    Broker broker;
    ASSERT_TRUE(broker.start());
    auto sub = std::make_unique<Subscriber>(broker.port(), "vvr-test-durable", true);
    ASSERT_TRUE(sub->wait_subscribed());
    auto pub = start_publisher(broker.port());
    ASSERT_TRUE(pub);
    ASSERT_TRUE(eventually([&] { return pub->counters().connected; }));
    pub->publish({EventPhase::opened, make_event("gate", 1), cv::Mat()});
    ASSERT_TRUE(eventually([&] {
        return sub->on("vvrtest/events").size() == 1 && sub->on("vvrtest/gate/entered").size() == 1;
    }));
    ASSERT_TRUE(eventually([&] { return pub->counters().in_flight == 0; }));

    broker.stop();
    ASSERT_TRUE(eventually([&] { return !pub->counters().connected; }));
    for (int n = 2; n <= 6; ++n)
        pub->publish({EventPhase::opened, make_event("gate", n), cv::Mat()});
    EXPECT_EQ(pub->counters().waiting, 10u);
    ASSERT_TRUE(broker.start());

    ASSERT_TRUE(eventually([&] {
        return sub->on("vvrtest/events").size() >= 6 && sub->on("vvrtest/gate/entered").size() >= 6;
    }));
    ASSERT_TRUE(
        eventually([&] { return pub->counters().waiting == 0 && pub->counters().in_flight == 0; }));
    // What was published while the broker was away, once each on each topic, in order. (Event
    // 1 may come twice: the broker's own redelivery to the subscriber's restored session.)
    for (const char* topic : {"vvrtest/events", "vvrtest/gate/entered"}) {
        std::vector<std::string> later;
        for (const auto& r : sub->on(topic)) {
            if (r.payload != payload_of(make_event("gate", 1), EventPhase::opened))
                later.push_back(r.payload);
        }
        ASSERT_EQ(later.size(), 5u) << topic;
        for (int n = 2; n <= 6; ++n)
            EXPECT_EQ(later[n - 2], payload_of(make_event("gate", n), EventPhase::opened))
                << topic << n;
    }
    const auto c = pub->counters();
    EXPECT_EQ(c.dropped, 0u);
    EXPECT_GE(c.connects, 2u);
}

TEST(MqttPublisher, ABoundedQueueDropsTheOldest) {
    Broker broker;
    ASSERT_TRUE(broker.start());
    auto sub = std::make_unique<Subscriber>(broker.port(), "vvr-test-durable2", true);
    ASSERT_TRUE(sub->wait_subscribed());
    auto pub = start_publisher(broker.port(), 4);
    ASSERT_TRUE(pub);
    ASSERT_TRUE(eventually([&] { return pub->counters().connected; }));
    broker.stop();
    ASSERT_TRUE(eventually([&] { return !pub->counters().connected; }));
    for (int n = 1; n <= 5; ++n)
        pub->publish({EventPhase::opened, make_event("gate", n), cv::Mat()});
    EXPECT_EQ(pub->counters().dropped, 6u);  // 10 messages, 4 kept: events 4 and 5
    ASSERT_TRUE(broker.start());
    ASSERT_TRUE(eventually([&] { return sub->on("vvrtest/events").size() >= 2; }));
    ASSERT_TRUE(
        eventually([&] { return pub->counters().waiting == 0 && pub->counters().in_flight == 0; }));
    const auto events = sub->on("vvrtest/events");
    ASSERT_EQ(events.size(), 2u);
    EXPECT_EQ(events[0].payload, payload_of(make_event("gate", 4), EventPhase::opened));
    EXPECT_EQ(events[1].payload, payload_of(make_event("gate", 5), EventPhase::opened));
}

// The publisher's socket cut under it (as a network fault would): the broker
// sends its last will, and the publisher is back online after reconnecting.
TEST(MqttPublisher, ALostConnectionLeavesItsLastWill) {
    Broker broker;
    ASSERT_TRUE(broker.start());
    Subscriber sub(broker.port(), "vvr-test-will", false);
    ASSERT_TRUE(sub.wait_subscribed());
    auto pub = start_publisher(broker.port());
    ASSERT_TRUE(pub);
    ASSERT_TRUE(eventually([&] { return !sub.on("vvrtest/availability").empty(); }));
    // Our process's sockets to the broker: the subscriber's and the publisher's.
    sockaddr_in mine{};
    socklen_t n = sizeof mine;
    ::getsockname(sub.socket(), reinterpret_cast<sockaddr*>(&mine), &n);
    int cut = -1;
    for (const auto& entry : fs::directory_iterator("/proc/self/fd")) {
        const int fd = std::atoi(entry.path().filename().c_str());
        struct stat st {};
        if (::fstat(fd, &st) != 0 || !S_ISSOCK(st.st_mode)) continue;
        sockaddr_in peer{}, local{};
        socklen_t pn = sizeof peer, ln = sizeof local;
        if (::getpeername(fd, reinterpret_cast<sockaddr*>(&peer), &pn) != 0 ||
            ::getsockname(fd, reinterpret_cast<sockaddr*>(&local), &ln) != 0)
            continue;
        if (peer.sin_family == AF_INET && ntohs(peer.sin_port) == broker.port() &&
            local.sin_port != mine.sin_port)
            cut = fd;
    }
    ASSERT_GE(cut, 0);
    ::shutdown(cut, SHUT_RDWR);
    ASSERT_TRUE(eventually([&] {
        const auto av = sub.on("vvrtest/availability");
        return av.size() >= 2 && av[1].payload == "offline";
    }));
    ASSERT_TRUE(eventually([&] {
        const auto av = sub.on("vvrtest/availability");
        return av.size() >= 3 && av.back().payload == "online";
    }));
    pub->publish({EventPhase::opened, make_event("gate", 7), cv::Mat()});
    ASSERT_TRUE(eventually([&] { return sub.on("vvrtest/events").size() == 1; }));
}

}  // namespace
}  // namespace vvr::server
