#pragma once

// The one queue type between stages (STYLE.md "Threads and queues"): bounded,
// with a named overflow policy, counting what it drops, and waking every
// waiter on close.

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <utility>

#include "vvr/config/result.hpp"

namespace vvr::pipeline {

enum class Overflow {
    block,        // the producer waits for room (no loss: files, flow -> bricker)
    drop_oldest,  // the oldest queued item is discarded and counted (live capture)
    drop_newest,  // the pushed item is discarded and counted
};

template <typename T>
class BoundedQueue {
  public:
    BoundedQueue(std::size_t capacity, Overflow policy) : capacity_(capacity), policy_(policy) {
        VVR_CHECK(capacity > 0, "a queue needs room for one item");
    }

    BoundedQueue(const BoundedQueue&) = delete;
    BoundedQueue& operator=(const BoundedQueue&) = delete;

    // Returns false if the queue is closed (the item is discarded, not counted)
    // or, with drop_newest, if the item was dropped.
    bool push(T item) {
        std::unique_lock lock(mu_);
        if (policy_ == Overflow::block) {
            not_full_.wait(lock, [&] { return closed_ || items_.size() < capacity_; });
        }
        if (closed_) return false;
        if (items_.size() >= capacity_) {
            ++dropped_;
            if (policy_ == Overflow::drop_newest) return false;
            items_.pop_front();
        }
        items_.push_back(std::move(item));
        ++pushed_;
        lock.unlock();
        not_empty_.notify_one();
        return true;
    }

    // Waits for an item; std::nullopt once the queue is closed and drained.
    std::optional<T> pop() {
        auto numbered = pop_numbered();
        if (!numbered) return std::nullopt;
        return std::move(numbered->second);
    }

    // As pop(), but gives up at `deadline`: then std::nullopt with *timed_out set.
    template <typename TimePoint>
    std::optional<T> pop_until(TimePoint deadline, bool* timed_out) {
        std::unique_lock lock(mu_);
        *timed_out =
            !not_empty_.wait_until(lock, deadline, [&] { return closed_ || !items_.empty(); });
        if (items_.empty()) return std::nullopt;
        ++popped_;
        std::optional<T> out(std::move(items_.front()));
        items_.pop_front();
        lock.unlock();
        not_full_.notify_one();
        return out;
    }

    // As pop(), with the item's position in dequeue order (0, 1, 2, ...
    // without gaps), so consumers on several threads can restore the order.
    std::optional<std::pair<std::uint64_t, T>> pop_numbered() {
        std::unique_lock lock(mu_);
        not_empty_.wait(lock, [&] { return closed_ || !items_.empty(); });
        if (items_.empty()) return std::nullopt;
        std::pair<std::uint64_t, T> out{popped_++, std::move(items_.front())};
        items_.pop_front();
        lock.unlock();
        not_full_.notify_one();
        return out;
    }

    // No more pushes; pops drain what is queued, then return std::nullopt.
    void close() {
        {
            std::lock_guard lock(mu_);
            closed_ = true;
        }
        not_empty_.notify_all();
        not_full_.notify_all();
    }

    std::uint64_t dropped() const {
        std::lock_guard lock(mu_);
        return dropped_;
    }
    std::uint64_t pushed() const {
        std::lock_guard lock(mu_);
        return pushed_;
    }
    std::size_t size() const {
        std::lock_guard lock(mu_);
        return items_.size();
    }
    std::size_t capacity() const { return capacity_; }
    Overflow policy() const { return policy_; }

  private:
    const std::size_t capacity_;
    const Overflow policy_;
    mutable std::mutex mu_;
    std::condition_variable not_empty_;
    std::condition_variable not_full_;
    std::deque<T> items_;        // guarded by mu_
    bool closed_ = false;        // guarded by mu_
    std::uint64_t dropped_ = 0;  // guarded by mu_
    std::uint64_t pushed_ = 0;   // guarded by mu_ (accepted items, dropped ones included)
    std::uint64_t popped_ = 0;   // guarded by mu_
};

}  // namespace vvr::pipeline
