#pragma once

// A real MQTT broker for the tests: Debian's mosquitto on a free loopback
// port, started and stopped by the test, and a subscriber (libmosquitto) that
// keeps what it receives.

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <mosquitto.h>
#include <netinet/in.h>
#include <pwd.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "loopback.hpp"

namespace vvr::test {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

// A mosquitto broker of our own. Persistent sessions survive its restarts
// (its store is written at SIGTERM), so a subscriber misses nothing published
// while it reconnects.
class Broker {
  public:
    Broker() : port_(free_port()) {
        dir_ = fs::path(::testing::TempDir()) /
               ("vvr_mqtt_" + std::to_string(::getpid()) + "_" + std::to_string(port_));
        fs::create_directories(dir_);
        const passwd* pw = ::getpwuid(::getuid());
        std::ofstream(dir_ / "mosquitto.conf")
            << "listener " << port_ << " 127.0.0.1\nallow_anonymous true\n"
            << "persistence true\npersistence_location " << dir_.string() << "/\n"
            << "autosave_interval 0\nlog_dest none\n"
            << "user " << (pw ? pw->pw_name : "root") << "\n";
    }
    ~Broker() {
        stop();
        fs::remove_all(dir_);
    }

    bool start() {
        const char* exe = fs::exists("/usr/sbin/mosquitto") ? "/usr/sbin/mosquitto" : "mosquitto";
        const std::string conf = (dir_ / "mosquitto.conf").string();
        pid_ = ::fork();
        if (pid_ == 0) {
            ::execlp(exe, exe, "-c", conf.c_str(), static_cast<char*>(nullptr));
            ::_exit(127);
        }
        return eventually([&] { return port_open(port_); });
    }

    void stop() {
        if (pid_ <= 0) return;
        ::kill(pid_, SIGTERM);
        int status = 0;
        ::waitpid(pid_, &status, 0);
        pid_ = -1;
    }

    int port() const { return port_; }

  private:
    int port_;
    fs::path dir_;
    pid_t pid_ = -1;
};

struct Received {
    std::string topic;
    std::string payload;
    bool retain = false;
};

// A subscriber to `filter` (a topic filter), QoS 1, on libmosquitto's own thread.
class Subscriber {
  public:
    Subscriber(int port, const std::string& id, bool persistent, std::string filter = "vvrtest/#")
        : filter_(std::move(filter)) {
        mosquitto_lib_init();
        m_ = mosquitto_new(id.c_str(), !persistent, this);
        mosquitto_message_callback_set(m_, [](mosquitto*, void* obj, const mosquitto_message* msg) {
            auto* self = static_cast<Subscriber*>(obj);
            std::lock_guard lock(self->mu_);
            self->got_.push_back({msg->topic,
                                  std::string(static_cast<const char*>(msg->payload),
                                              static_cast<std::size_t>(msg->payloadlen)),
                                  msg->retain});
        });
        mosquitto_connect_callback_set(m_, [](mosquitto* m, void* obj, int rc) {
            auto* self = static_cast<Subscriber*>(obj);
            if (rc == 0) mosquitto_subscribe(m, nullptr, self->filter_.c_str(), 1);
            std::lock_guard lock(self->mu_);
            ++self->connects_;
        });
        mosquitto_subscribe_callback_set(m_, [](mosquitto*, void* obj, int, int, const int*) {
            auto* self = static_cast<Subscriber*>(obj);
            std::lock_guard lock(self->mu_);
            ++self->subscribed_;
        });
        mosquitto_reconnect_delay_set(m_, 1, 1, false);
        mosquitto_connect(m_, "127.0.0.1", port, 30);
        mosquitto_loop_start(m_);
    }
    ~Subscriber() {
        mosquitto_disconnect(m_);
        mosquitto_loop_stop(m_, false);
        mosquitto_destroy(m_);
    }
    bool wait_subscribed(int n = 1) {
        return eventually([&] {
            std::lock_guard lock(mu_);
            return subscribed_ >= n;
        });
    }
    std::vector<Received> got() const {
        std::lock_guard lock(mu_);
        return got_;
    }
    std::vector<Received> on(const std::string& topic) const {
        std::vector<Received> out;
        for (const auto& r : got())
            if (r.topic == topic) out.push_back(r);
        return out;
    }
    int socket() const { return mosquitto_socket(m_); }

  private:
    std::string filter_;
    mosquitto* m_;
    mutable std::mutex mu_;
    std::vector<Received> got_;
    int connects_ = 0;
    int subscribed_ = 0;
};

}  // namespace vvr::test
