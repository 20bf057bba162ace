// Runs one tracker the way the hub serves a UDP tracker (issue 11): a core::EventLoop on
// its own thread, which drains the tracker's ring after every dispatch as the hub thread
// does, and the tracker's thread, whose context carries the loop so net::receive_loop
// attaches there and parks. Header-only; for tests only.
#pragma once

#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <thread>

#include "core/event_loop.hpp"
#include "core/spsc_ring.hpp"
#include "core/tracker.hpp"
#include "core/waker.hpp"

namespace mh::testing {

class LoopServedTracker {
 public:
  // `on_frame` runs on the loop's thread for every frame the tracker publishes.
  LoopServedTracker(core::Tracker& tracker, std::function<void(const core::Frame&)> on_frame,
                    std::size_t ring_capacity = 64)
      : ring_(ring_capacity), on_frame_(std::move(on_frame)) {
    loop_.set_after_dispatch([this] {
      for (; const core::Frame* f = ring_.front(); ring_.pop()) on_frame_(*f);
    });
    loop_thread_ = std::jthread([this] {
      while (!loop_stop_.load()) loop_.run_once(core::kNoDeadline);
      loop_.close();
    });
    tracker_thread_ = std::jthread([this, &tracker](std::stop_token st) {
      auto log = std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::null_sink_mt>());
      core::TrackerContext ctx(1, st, ring_, waker_, stats_, log);
      ctx.set_event_loop(&loop_, true);
      tracker.run(ctx);
    });
  }
  ~LoopServedTracker() { stop(); }

  core::EventLoop& loop() { return loop_; }
  core::TrackerStats& stats() { return stats_; }

  // Stops and joins the tracker's thread (its sources leave the loop); returns how long
  // that took.
  std::chrono::steady_clock::duration stop_tracker() {
    const auto t0 = std::chrono::steady_clock::now();
    tracker_thread_.request_stop();
    if (tracker_thread_.joinable()) tracker_thread_.join();
    return std::chrono::steady_clock::now() - t0;
  }
  // The tracker, then the loop.
  void stop() {
    stop_tracker();
    loop_stop_ = true;
    waker_.notify();
    if (loop_thread_.joinable()) loop_thread_.join();
  }

 private:
  core::Waker waker_;
  core::EventLoop loop_{waker_};
  core::SpscRing<core::Frame> ring_;
  core::TrackerStats stats_;
  std::function<void(const core::Frame&)> on_frame_;
  std::atomic<bool> loop_stop_{false};
  std::jthread loop_thread_, tracker_thread_;
};

}  // namespace mh::testing
