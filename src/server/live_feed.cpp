#include "server/live_feed.hpp"

#include <cstring>

#include "core/time.hpp"

namespace mh::server {

LiveFeed::LiveFeed() : events_(kEventCapacity) {}

LiveFeed::Slot* LiveFeed::slot_for(core::TrackerId id) {
  if (id > core::kMaxTrackerId) return nullptr;
  const auto s = slot_of_[id].load(std::memory_order_relaxed);
  if (s) return &slots_[s - 1];
  for (std::size_t i = 0; i < kSlots; ++i) {
    if (slots_[i].tracker.load(std::memory_order_relaxed) >= 0) continue;
    slots_[i].latency_us.store(-1.0f, std::memory_order_relaxed);
    slots_[i].tracker.store(id, std::memory_order_release);
    slot_of_[id].store(static_cast<std::uint8_t>(i + 1), std::memory_order_relaxed);
    return &slots_[i];
  }
  return nullptr;
}

void LiveFeed::on_frame(const core::Frame& frame) {
  Slot* slot = slot_for(frame.tracker_id);
  if (!slot) {
    trackers_dropped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  if (watched_.load(std::memory_order_relaxed)) {
      core::Frame& dst = slot->buffer.write_buffer();
    // Copy only the skeletons in use: a full Frame is ~11 KB, a typical one a tenth of it.
    dst.tracker_id = frame.tracker_id;
    dst.sequence = frame.sequence;
    dst.source_time_ns = frame.source_time_ns;
    dst.receive_time_ns = frame.receive_time_ns;
    dst.skeleton_count = frame.skeleton_count;
    for (std::size_t i = 0; i < frame.skeleton_count; ++i) dst.skeletons[i] = frame.skeletons[i];
    slot->buffer.publish();
  }

  const float lat = static_cast<float>(core::now_ns() - frame.receive_time_ns) * 1e-3f;
  const float prev = slot->latency_us.load(std::memory_order_relaxed);
  slot->latency_us.store(prev < 0 ? lat : prev + 0.05f * (lat - prev), std::memory_order_relaxed);
  frames_.fetch_add(1, std::memory_order_relaxed);
}

void LiveFeed::on_event(const core::HubEvent& e) {
  if (e.kind == core::HubEvent::Kind::TrackerRemoved && e.tracker_id <= core::kMaxTrackerId) {
    if (const auto s = slot_of_[e.tracker_id].load(std::memory_order_relaxed)) {
      slot_of_[e.tracker_id].store(0, std::memory_order_relaxed);
      slots_[s - 1].tracker.store(-1, std::memory_order_release);
    }
  }
  if (!watched_.load(std::memory_order_relaxed)) return;  // no reader: nothing to keep
  if (auto* slot = events_.try_reserve()) {
    *slot = e;
    events_.commit();
  } else {
    events_dropped_.fetch_add(1, std::memory_order_relaxed);
  }
}

bool LiveFeed::pop_event(core::HubEvent& out) {
  auto* e = events_.front();
  if (!e) return false;
  out = *e;
  events_.pop();
  return true;
}

double LiveFeed::latency_us(core::TrackerId id) const {
  if (id > core::kMaxTrackerId) return -1;
  const auto s = slot_of_[id].load(std::memory_order_relaxed);
  if (!s) return -1;
  return slots_[s - 1].latency_us.load(std::memory_order_relaxed);
}

nlohmann::json LiveFeed::status() const {
  return {{"frames", frames_.load(std::memory_order_relaxed)},
          {"events_dropped", events_dropped_.load(std::memory_order_relaxed)},
          {"frames_without_slot", trackers_dropped_.load(std::memory_order_relaxed)}};
}

}  // namespace mh::server
