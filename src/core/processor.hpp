// The processor interface: a hub-thread stage that derives new frames from tracker frames
// (a fusion group's fused skeletons). Its frames enter the hub under the processor's own
// tracker id, get hub skeleton ids, timeouts and posture like any tracker's, and go to
// every output.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <span>

#include "core/skeleton.hpp"

namespace mh::core {

// Thread-safety: every call comes from the hub thread. Must not block, allocate per frame
// or log per frame (it is on the real-time path).
class Processor {
 public:
  virtual ~Processor() = default;
  // Every tracker frame after transform, id mapping and posture (hub space).
  virtual void on_frame(const Frame& frame) = 0;
  // Called after every batch of tracker frames and when `next_due_ns` (set by the previous
  // call) passes. Fills up to out.size() frames (skeletons' source_id = the processor's
  // own stable person id) and returns how many. Set next_due_ns to the next time it wants
  // to be called without new frames (INT64_MAX: only when frames arrive).
  virtual std::size_t poll(std::int64_t now_ns, std::span<Frame> out, std::int64_t& next_due_ns) = 0;
  // Properties for status displays (the hub's status "info"), such as the accuracy each
  // fusion member is weighed by. The one call from any thread: return what does not
  // change after construction (or atomics).
  virtual nlohmann::json info() const { return nlohmann::json::object(); }
};

}  // namespace mh::core
