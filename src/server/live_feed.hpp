// The control server's view of the real-time stream: an Output that keeps the latest
// frame of every tracker and the hub's events, for the WebSocket feed to read.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <nlohmann/json.hpp>

#include "core/output.hpp"
#include "core/spsc_ring.hpp"
#include "server/triple_buffer.hpp"

namespace mh::server {

// The type string the feed is registered under in the hub's output list. It is not a
// registry type: the server skips it when persisting and refuses to delete it.
inline constexpr const char* kLiveFeedType = "control-server-feed";

// Thread-safety: on_frame/on_event come from the hub thread (the single writer); the
// reader functions (take_latest, pop_event) must be called from one thread at a time
// (the server's broadcast strand); status() and latency_us() from any thread.
// The hub thread side never allocates, locks or waits: frames go into a per-tracker
// latest-wins triple buffer, events into a bounded ring (overflow is counted).
class LiveFeed final : public core::Output {
 public:
  static constexpr std::size_t kSlots = 64;           // trackers shown at once
  static constexpr std::size_t kEventCapacity = 1024;

  LiveFeed();

  void on_frame(const core::Frame& frame) override;
  void on_event(const core::HubEvent& e) override;
  nlohmann::json status() const override;

  // Whether a WebSocket client reads the feed (the server sets it; true until then).
  // Unwatched, the hub thread keeps only the per-tracker latency: no frame copies and no
  // events queued, so the live feed costs nothing when no one watches.
  void set_watched(bool watched) { watched_.store(watched, std::memory_order_relaxed); }
  bool watched() const { return watched_.load(std::memory_order_relaxed); }

  // Reader: calls f(const core::Frame&) with the newest frame of every tracker whose last
  // frame arrived less than `max_age_ns` before `now_ns`.
  template <typename F>
  void for_each_latest(std::int64_t now_ns, std::int64_t max_age_ns, F&& f) {
    for (auto& slot : slots_) {
      const int tracker = slot.tracker.load(std::memory_order_acquire);
      if (tracker < 0) continue;
      slot.buffer.take();
      const core::Frame& frame = slot.buffer.read();
      if (frame.tracker_id != tracker || frame.receive_time_ns <= 0) continue;  // slot was reused
      if (now_ns - frame.receive_time_ns > max_age_ns) continue;
      f(frame);
    }
  }
  // Reader: the oldest queued event, false when none.
  bool pop_event(core::HubEvent& out);

  // Hub-added latency of a tracker's frames up to this output (receive time to here),
  // smoothed, microseconds; -1 if the tracker has sent nothing. Any thread.
  double latency_us(core::TrackerId id) const;

 private:
  struct Slot {
    std::atomic<int> tracker{-1};  // tracker id, -1 = free
    TripleBuffer<core::Frame> buffer;
    std::atomic<float> latency_us{-1.0f};
  };
  Slot* slot_for(core::TrackerId id);  // hub thread: finds or claims a slot

  std::array<Slot, kSlots> slots_;
  // tracker id -> slot index + 1 (0 = none); written by the hub thread only.
  std::array<std::atomic<std::uint8_t>, core::kMaxTrackerId + 1> slot_of_{};
  core::SpscRing<core::HubEvent> events_;
  std::atomic<std::uint64_t> frames_{0}, events_dropped_{0}, trackers_dropped_{0};
  std::atomic<bool> watched_{true};
};

}  // namespace mh::server
