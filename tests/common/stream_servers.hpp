#pragma once

// Real network cameras for the tests, on loopback: an RTSP server (GStreamer's
// gst-rtsp-server through tests/common/rtsp_server.py, H.264 from x264) and an
// HTTP MJPEG server (multipart/x-mixed-replace, as IP cameras send it), each
// serving the frames of a synthetic scene in a loop at the scene's rate.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <thread>
#include <tuple>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "loopback.hpp"
#include "vvr/pipeline/source/synthetic.hpp"

namespace vvr::test {

// The frames of a synthetic scene (spec as after "synthetic:"), BGR.
inline std::vector<cv::Mat> scene_frames(std::string_view spec) {
    auto scene = pipeline::parse_synthetic_scene(spec);
    if (!scene) throw std::runtime_error(scene.error().message);
    std::vector<cv::Mat> frames;
    for (std::int64_t i = 0; i < (*scene)->frame_count(); ++i) {
        cv::Mat f;
        (*scene)->render(i, f);
        frames.push_back(f.clone());
    }
    return frames;
}

// The frames a server sends: BGR images, 0000.png ... in `dir` for the RTSP server.
inline void write_frames(const std::vector<cv::Mat>& frames, const fs::path& dir) {
    fs::create_directories(dir);
    for (std::size_t i = 0; i < frames.size(); ++i) {
        char name[32];
        std::snprintf(name, sizeof name, "%04zu.png", i);
        cv::imwrite((dir / name).string(), frames[i]);
    }
}

// rtsp://127.0.0.1:PORT/scene, H.264 at `fps`; optionally only for one user.
class RtspServer {
  public:
    RtspServer(const std::vector<cv::Mat>& frames, int fps = 25, std::string user = {},
               std::string password = {})
        : port_(free_port()), fps_(fps), user_(std::move(user)), password_(std::move(password)) {
        dir_ = fs::temp_directory_path() /
               ("vvr_rtsp_" + std::to_string(::getpid()) + "_" + std::to_string(port_));
        write_frames(frames, dir_);
    }
    ~RtspServer() {
        stop();
        fs::remove_all(dir_);
    }
    RtspServer(const RtspServer&) = delete;
    RtspServer& operator=(const RtspServer&) = delete;

    // Starts the server (again, after stop(): same port) and waits until it listens.
    bool start() {
        const std::string script = std::string(VVR_SOURCE_DIR) + "/tests/common/rtsp_server.py";
        std::vector<std::string> args = {"/usr/bin/python3", script,  std::to_string(port_),
                                         dir_.string(),      "--fps", std::to_string(fps_)};
        if (!user_.empty()) {
            args.insert(args.end(), {"--user", user_, "--password", password_});
        }
        pid_ = ::fork();
        if (pid_ == 0) {
            std::vector<char*> argv;
            for (auto& a : args) argv.push_back(a.data());
            argv.push_back(nullptr);
            ::unsetenv("LD_PRELOAD");  // a fake camera preloaded into the test is not the server's
            ::execv(argv[0], argv.data());
            ::_exit(127);
        }
        return eventually([&] { return port_open(port_); }, 15000ms);
    }

    void stop() {
        if (pid_ <= 0) return;
        ::kill(pid_, SIGCONT);
        ::kill(pid_, SIGTERM);
        int status = 0;
        ::waitpid(pid_, &status, 0);
        pid_ = -1;
    }

    // Freezes the server (SIGSTOP): connections stay open and silent, like a hung camera.
    void freeze() {
        if (pid_ > 0) ::kill(pid_, SIGSTOP);
    }
    void thaw() {
        if (pid_ > 0) ::kill(pid_, SIGCONT);
    }

    int port() const { return port_; }
    std::string url(const std::string& userinfo = {}) const {
        return "rtsp://" + (userinfo.empty() ? "" : userinfo + "@") +
               "127.0.0.1:" + std::to_string(port_) + "/scene";
    }

  private:
    int port_;
    int fps_;
    std::string user_;
    std::string password_;
    fs::path dir_;
    pid_t pid_ = -1;
};

// http://127.0.0.1:PORT/video.mjpg: each client gets the frames from the
// first, JPEG-encoded, one part each 1/fps s, until it hangs up or the server
// stops. Any other path is 404.
class MjpegServer {
  public:
    MjpegServer(std::vector<cv::Mat> frames, int fps = 25) : fps_(fps) {
        for (const auto& f : frames) {
            std::vector<unsigned char> jpeg;
            cv::imencode(".jpg", f, jpeg, {cv::IMWRITE_JPEG_QUALITY, 95});
            jpegs_.emplace_back(jpeg.begin(), jpeg.end());
        }
        std::tie(listen_, port_) = listen_loopback();
        acceptor_ = std::thread([this] { accept_loop(); });
    }
    ~MjpegServer() {
        stop_ = true;
        ::shutdown(listen_, SHUT_RDWR);
        ::close(listen_);
        acceptor_.join();
        for (auto& t : clients_) t.join();
    }
    MjpegServer(const MjpegServer&) = delete;
    MjpegServer& operator=(const MjpegServer&) = delete;

    int port() const { return port_; }
    std::string url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/video.mjpg"; }

  private:
    void accept_loop() {
        for (;;) {
            const int fd = ::accept(listen_, nullptr, nullptr);
            if (fd < 0 || stop_) {
                if (fd >= 0) ::close(fd);
                return;
            }
            clients_.emplace_back([this, fd] { serve(fd); });
        }
    }

    static bool send_all(int fd, const void* data, std::size_t n) {
        const auto* p = static_cast<const char*>(data);
        while (n > 0) {
            const ssize_t k = ::send(fd, p, n, MSG_NOSIGNAL);
            if (k <= 0) return false;
            p += k;
            n -= static_cast<std::size_t>(k);
        }
        return true;
    }

    void serve(int fd) {
        std::string request;
        char buf[1024];
        while (request.find("\r\n\r\n") == std::string::npos && request.size() < 8192) {
            const ssize_t k = ::recv(fd, buf, sizeof buf, 0);
            if (k <= 0) break;
            request.append(buf, static_cast<std::size_t>(k));
        }
        if (!request.starts_with("GET /video.mjpg ")) {
            const std::string reply = "HTTP/1.0 404 Not Found\r\nContent-Length: 0\r\n\r\n";
            send_all(fd, reply.data(), reply.size());
            ::close(fd);
            return;
        }
        const std::string head =
            "HTTP/1.0 200 OK\r\nContent-Type: multipart/x-mixed-replace;boundary=frame\r\n"
            "Cache-Control: no-cache\r\n\r\n";
        bool ok = send_all(fd, head.data(), head.size());
        const auto start = std::chrono::steady_clock::now();
        for (std::size_t i = 0; ok && !stop_; ++i) {
            const std::string& jpeg = jpegs_[i % jpegs_.size()];
            const std::string part = "--frame\r\nContent-Type: image/jpeg\r\nContent-Length: " +
                                     std::to_string(jpeg.size()) + "\r\n\r\n";
            ok = send_all(fd, part.data(), part.size()) && send_all(fd, jpeg.data(), jpeg.size()) &&
                 send_all(fd, "\r\n", 2);
            std::this_thread::sleep_until(start + std::chrono::microseconds(1000000 / fps_) *
                                                      static_cast<long>(i + 1));
        }
        ::close(fd);
    }

    int fps_;
    std::vector<std::string> jpegs_;
    int listen_ = -1;
    int port_ = 0;
    std::atomic<bool> stop_{false};
    std::thread acceptor_;
    std::vector<std::thread> clients_;
};

}  // namespace vvr::test
