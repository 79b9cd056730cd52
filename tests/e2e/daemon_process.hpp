#pragma once

// Runs vvrd as a child process for a test: arguments, extra environment,
// the viewer URL it prints on stdout, its log (stderr) in a file, and a stop
// by signal with the time it took.

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace vvr::test {

class DaemonProcess {
  public:
    DaemonProcess(const std::string& exe, const std::vector<std::string>& args,
                  const std::vector<std::string>& env, const std::string& log_path)
        : log_path_(log_path), state_dir_(std::filesystem::absolute(log_path + ".state").string()) {
        // The daemon's event store (its default folder, $XDG_STATE_HOME/vvr) beside its log,
        // never in the user's home.
        std::error_code ec;
        std::filesystem::remove_all(state_dir_, ec);
        const std::string state_env = "XDG_STATE_HOME=" + state_dir_;
        int out[2];
        if (::pipe(out) != 0) return;
        pid_ = ::fork();
        if (pid_ == 0) {
            ::dup2(out[1], STDOUT_FILENO);
            const int log = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
            if (log >= 0) ::dup2(log, STDERR_FILENO);
            ::close(out[0]);
            ::close(out[1]);
            ::putenv(const_cast<char*>(state_env.c_str()));
            for (const auto& e : env) ::putenv(const_cast<char*>(e.c_str()));
            std::vector<char*> argv;
            argv.push_back(const_cast<char*>(exe.c_str()));
            for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
            argv.push_back(nullptr);
            ::execv(exe.c_str(), argv.data());
            ::_exit(127);
        }
        ::close(out[1]);
        stdout_fd_ = out[0];
    }

    ~DaemonProcess() {
        if (pid_ > 0 && !exited_) {
            ::kill(pid_, SIGKILL);
            ::waitpid(pid_, nullptr, 0);
        }
        if (stdout_fd_ >= 0) ::close(stdout_fd_);
        std::error_code ec;
        std::filesystem::remove_all(state_dir_, ec);
    }

    DaemonProcess(const DaemonProcess&) = delete;
    DaemonProcess& operator=(const DaemonProcess&) = delete;

    // The first stdout line (the viewer URL), or nullopt if the daemon exits
    // or says nothing in time.
    std::optional<std::string> wait_for_url(
        std::chrono::seconds timeout = std::chrono::seconds(60)) {
        std::string line;
        const auto deadline = std::chrono::steady_clock::now() + timeout;
        while (std::chrono::steady_clock::now() < deadline) {
            pollfd p{stdout_fd_, POLLIN, 0};
            if (::poll(&p, 1, 100) > 0) {
                char c;
                const ssize_t n = ::read(stdout_fd_, &c, 1);
                if (n <= 0) return std::nullopt;
                if (c == '\n') return line;
                line.push_back(c);
            }
        }
        return std::nullopt;
    }

    pid_t pid() const { return pid_; }

    static int port_of(const std::string& url) {
        const auto colon = url.rfind(':');
        return colon == std::string::npos ? 0 : std::atoi(url.c_str() + colon + 1);
    }

    // Sends `sig`; the exit status, or nullopt if it did not exit in time.
    std::optional<int> stop(int sig, std::chrono::milliseconds timeout,
                            std::chrono::milliseconds* took = nullptr) {
        const auto t0 = std::chrono::steady_clock::now();
        ::kill(pid_, sig);
        return wait(timeout, t0, took);
    }

    // Waits for the process to exit by itself.
    std::optional<int> wait(
        std::chrono::milliseconds timeout,
        std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now(),
        std::chrono::milliseconds* took = nullptr) {
        while (std::chrono::steady_clock::now() - t0 < timeout) {
            int status = 0;
            if (::waitpid(pid_, &status, WNOHANG) == pid_) {
                exited_ = true;
                if (took) {
                    *took = std::chrono::duration_cast<std::chrono::milliseconds>(
                        std::chrono::steady_clock::now() - t0);
                }
                return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        return std::nullopt;
    }

    std::string log() const {
        std::ifstream in(log_path_);
        std::stringstream ss;
        ss << in.rdbuf();
        return ss.str();
    }

  private:
    std::string log_path_;
    std::string state_dir_;
    pid_t pid_ = -1;
    int stdout_fd_ = -1;
    bool exited_ = false;
};

}  // namespace vvr::test
