// Runs one tracker plug-in on its own thread, as the hub does, and collects the frames it
// publishes, so tracker tests need no hub. Header-only; for tests only.
#pragma once

#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "core/spsc_ring.hpp"
#include "core/tracker.hpp"
#include "core/waker.hpp"

namespace mh::testing {

class TrackerHarness {
 public:
  explicit TrackerHarness(std::unique_ptr<core::Tracker> tracker, core::TrackerId id = 1,
                          std::size_t ring_capacity = 256)
      : tracker_(std::move(tracker)), id_(id), ring_(ring_capacity),
        log_(std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::null_sink_mt>())) {}
  ~TrackerHarness() { stop(); }

  core::Tracker& tracker() { return *tracker_; }
  core::TrackerStats& stats() { return stats_; }

  void start() {
    thread_ = std::jthread([this](std::stop_token st) {
      core::TrackerContext ctx(id_, st, ring_, waker_, stats_, log_);
      stats_.state = core::TrackerState::Running;
      try {
        tracker_->run(ctx);
        stats_.state = st.stop_requested() ? core::TrackerState::Stopped : core::TrackerState::Finished;
      } catch (const std::exception& e) {
        stats_.last_error.set(e.what());
        stats_.state = core::TrackerState::Failed;
      }
      waker_.notify();
    });
  }
  void stop() {
    if (thread_.joinable()) {
      thread_.request_stop();
      thread_.join();
    }
    drain();
  }

  // Collects frames until `count` have arrived in total, the tracker ended, or `timeout`.
  // Returns all frames collected so far.
  const std::vector<core::Frame>& collect(std::size_t count,
                                          std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (frames_.size() < count && std::chrono::steady_clock::now() < deadline) {
      drain();
      if (frames_.size() >= count) break;
      const auto st = stats_.state.load();
      if (st == core::TrackerState::Finished || st == core::TrackerState::Failed) {
        drain();
        break;
      }
      waker_.wait_for(std::chrono::milliseconds(20));
    }
    drain();
    return frames_;
  }
  const std::vector<core::Frame>& frames() const { return frames_; }

  // Collects frames until one with `sequence` has arrived at index `from` or later; returns
  // its index, or SIZE_MAX if the tracker ended or nothing arrived within `timeout`.
  std::size_t await_sequence(std::uint64_t sequence, std::size_t from = 0,
                             std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    for (std::size_t n = from;;) {
      collect(n + 1, timeout);
      if (frames_.size() <= n) return SIZE_MAX;
      for (; n < frames_.size(); ++n)
        if (frames_[n].sequence == sequence) return n;
    }
  }

 private:
  void drain() {
    while (auto* f = ring_.front()) {
      frames_.push_back(*f);
      ring_.pop();
    }
  }

  std::unique_ptr<core::Tracker> tracker_;
  core::TrackerId id_;
  core::SpscRing<core::Frame> ring_;
  core::Waker waker_;
  core::TrackerStats stats_;
  std::shared_ptr<spdlog::logger> log_;
  std::vector<core::Frame> frames_;
  std::jthread thread_;
};

}  // namespace mh::testing
