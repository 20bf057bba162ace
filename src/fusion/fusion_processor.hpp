// The "fusion" processor type: a [[fusion]] group's FusionEngine on the hub thread,
// emitting fused skeletons as data arrives or at a fixed rate.
//
// Thread-safety: hub thread only (core::Processor contract). No allocation per frame.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "core/processor.hpp"
#include "fusion/fusion.hpp"

namespace mh::fusion {

// Fills `member_types` for members the config leaves out from the hub's tracker types,
// so per-type default accuracies apply without the user repeating each member's type.
nlohmann::json with_member_types(nlohmann::json params, const std::map<core::TrackerId, std::string>& tracker_types);

class FusionProcessor : public core::Processor {
 public:
  explicit FusionProcessor(FusionConfig config)
      : engine_(std::move(config)),
        period_ns_(engine_.config().rate > 0 ? static_cast<std::int64_t>(1e9 / engine_.config().rate) : 0),
        info_({{"members", accuracy_status(engine_.config())}}) {}
  void on_frame(const core::Frame& frame) override { engine_.add_frame(frame); }
  std::size_t poll(std::int64_t now_ns, std::span<core::Frame> out, std::int64_t& next_due_ns) override;
  const FusionEngine& engine() const { return engine_; }
  // {"members": accuracy_status(config)}: fixed at construction, so safe from any thread.
  nlohmann::json info() const override { return info_; }

 private:
  FusionEngine engine_;
  std::int64_t period_ns_;
  std::int64_t next_tick_ns_ = 0;
  const nlohmann::json info_;
};

}  // namespace mh::fusion
