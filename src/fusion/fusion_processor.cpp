#include "fusion/fusion_processor.hpp"

#include <spdlog/spdlog.h>

#include "core/registry.hpp"
#include "fusion/staged_tracker.hpp"

namespace mh::fusion {

nlohmann::json with_member_types(nlohmann::json params, const std::map<core::TrackerId, std::string>& tracker_types) {
  if (!params.contains("members") || !params.at("members").is_array()) return params;
  auto& types = params["member_types"];
  if (!types.is_object()) types = nlohmann::json::object();
  for (const auto& m : params.at("members")) {
    if (!m.is_number_integer()) continue;
    const auto id = m.get<core::TrackerId>();
    const std::string key = std::to_string(id);
    if (types.contains(key)) continue;  // an explicit type wins
    if (auto it = tracker_types.find(id); it != tracker_types.end()) types[key] = it->second;
  }
  return params;
}

std::size_t FusionProcessor::poll(std::int64_t now, std::span<core::Frame> out, std::int64_t& next_due) {
  next_due = INT64_MAX;
  if (out.empty()) return 0;
  if (period_ns_ == 0) {
    if (!engine_.has_new_data()) return 0;
    return engine_.fuse(engine_.latest_time_ns(), out[0]) ? 1 : 0;
  }
  if (next_tick_ns_ == 0) next_tick_ns_ = now;
  if (now < next_tick_ns_) {
    next_due = next_tick_ns_;
    return 0;
  }
  next_tick_ns_ += period_ns_;
  if (next_tick_ns_ <= now) next_tick_ns_ = now + period_ns_;  // fell behind: no burst
  next_due = next_tick_ns_;
  return engine_.fuse(now - core::seconds_to_ns(engine_.config().delay), out[0]) ? 1 : 0;
}

}  // namespace mh::fusion

void mh_register_processor_fusion(mh::core::Registry& r) {
  using namespace mh::fusion;
  r.processors.add(mh::core::ProcessorType{
      .id = "fusion",
      .name = "Skeleton fusion",
      .description = "Fuses the skeletons of member trackers (already calibrated into hub space) into one skeleton "
                     "per person: association, confidence x accuracy weighting, quaternion averaging, missing "
                     "joints, bone lengths, latency compensation, optional filter",
      .params = fusion_param_specs(),
      .create = [](const mh::core::Params& p, const mh::core::FactoryEnv& env) -> std::unique_ptr<mh::core::Processor> {
        auto config = parse_fusion_config(with_member_types(p.json(), env.tracker_types), env.tracker_accuracy);
        for (const auto& w : accuracy_warnings(config)) spdlog::warn("fusion: {}", w);
        return std::make_unique<FusionProcessor>(std::move(config));
      },
  });
  r.decorate_tracker = &decorate_tracker;
}
