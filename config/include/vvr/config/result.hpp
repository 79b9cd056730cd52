#pragma once

// Error values for expected failures (bad input, missing files, bad config).
// Broken invariants are not errors: they abort through VVR_CHECK.

#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>
#include <variant>

namespace vvr {

// What went wrong decides the exit code of the command-line tools.
enum class ErrorKind {
    usage,      // bad command line, bad config, bad input syntax: exit 2
    input,      // a file, device or stream that cannot be read: exit 1
    runtime,    // anything else that failed while running: exit 1
    no_signal,  // an input that is there but delivers nothing (a silent camera): exit 1
};

struct Error {
    ErrorKind kind = ErrorKind::runtime;
    std::string message;  // names the place: file, key path, frame, parameter
};

inline Error usage_error(std::string message) { return {ErrorKind::usage, std::move(message)}; }
inline Error input_error(std::string message) { return {ErrorKind::input, std::move(message)}; }
inline Error runtime_error(std::string message) { return {ErrorKind::runtime, std::move(message)}; }

// A value or an Error. Deliberately small: check ok(), then take value() or error().
template <typename T>
class [[nodiscard]] Result {
  public:
    Result(T value) : v_(std::move(value)) {}      // NOLINT(google-explicit-constructor)
    Result(Error error) : v_(std::move(error)) {}  // NOLINT(google-explicit-constructor)

    bool ok() const { return v_.index() == 0; }
    explicit operator bool() const { return ok(); }

    T& value() & { return std::get<0>(v_); }
    const T& value() const& { return std::get<0>(v_); }
    T&& value() && { return std::get<0>(std::move(v_)); }
    const Error& error() const { return std::get<1>(v_); }

    T* operator->() { return &value(); }
    const T* operator->() const { return &value(); }
    T& operator*() & { return value(); }
    const T& operator*() const& { return value(); }

  private:
    std::variant<T, Error> v_;
};

// A Result without a value.
class [[nodiscard]] Status {
  public:
    Status() = default;
    Status(Error error)
        : error_(std::move(error)), ok_(false) {}  // NOLINT(google-explicit-constructor)

    bool ok() const { return ok_; }
    explicit operator bool() const { return ok_; }
    const Error& error() const { return error_; }

  private:
    Error error_;
    bool ok_ = true;
};

[[noreturn]] inline void check_failed(const char* expr, const char* file, int line,
                                      const char* msg) {
    std::fprintf(stderr, "%s:%d: check failed: %s%s%s\n", file, line, expr, msg[0] ? ": " : "",
                 msg);
    std::abort();
}

}  // namespace vvr

// Always-on invariant check; a failure is a bug, not bad input.
#define VVR_CHECK(cond, ...)                                                         \
    do {                                                                             \
        if (!(cond)) ::vvr::check_failed(#cond, __FILE__, __LINE__, "" __VA_ARGS__); \
    } while (0)
