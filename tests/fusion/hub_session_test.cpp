// Through a real hub: a CalibrationSession recovers a simulated tracker's frame and time
// offset from live frames, and a fusion group then emits one fused person under its own id.
#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "core/registry.hpp"
#include "fusion/calibration.hpp"
#include "fusion_test_util.hpp"
#include "hub/hub.hpp"
#include "support/wait.hpp"

void mh_register_tracker_synthetic(mh::core::Registry& r);
void mh_register_processor_fusion(mh::core::Registry& r);

namespace mh::fusion {
namespace {

class Collect : public core::Output {
 public:
  explicit Collect(core::TrackerId id) : id_(id) {}
  void on_frame(const core::Frame& f) override {
    if (f.tracker_id != id_) return;
    std::lock_guard lock(m_);
    ++frames_;
    for (std::uint8_t i = 0; i < f.skeleton_count; ++i) ids_.insert(f.skeletons[i].source_id);
    max_people_ = std::max<std::size_t>(max_people_, f.skeleton_count);
  }
  std::size_t frames() {
    std::lock_guard lock(m_);
    return frames_;
  }
  std::set<std::uint64_t> ids() {
    std::lock_guard lock(m_);
    return ids_;
  }
  std::size_t max_people() {
    std::lock_guard lock(m_);
    return max_people_;
  }

 private:
  core::TrackerId id_;
  std::mutex m_;
  std::size_t frames_ = 0, max_people_ = 0;
  std::set<std::uint64_t> ids_;
};

// Each synthetic tracker's start time, from its first frame: it stamps frame k with
// start + k / rate, so the two trackers' start skew (which adds to the time offset the
// calibration must find) is known exactly, however loaded the machine is.
class StartTimes : public core::Output {
 public:
  explicit StartTimes(std::map<core::TrackerId, double> rates) : rates_(std::move(rates)) {}
  void on_frame(const core::Frame& f) override {
    auto it = rates_.find(f.tracker_id);
    if (it == rates_.end()) return;
    std::lock_guard lock(m_);
    if (!starts_.count(f.tracker_id))
      starts_[f.tracker_id] = f.source_time_ns - std::llround(static_cast<double>(f.sequence) * 1e9 / it->second);
  }
  // Seconds tracker `b` started after tracker `a`.
  double skew_s(core::TrackerId a, core::TrackerId b) {
    std::lock_guard lock(m_);
    return static_cast<double>(starts_.at(b) - starts_.at(a)) * 1e-9;
  }

 private:
  std::map<core::TrackerId, double> rates_;
  std::mutex m_;
  std::map<core::TrackerId, std::int64_t> starts_;
};

using mh::testing::wait_until;

TEST(HubCalibration, SessionRecoversASimulatedTrackersFrameThenTheGroupFusesOnePerson) {
  core::Registry reg;
  mh_register_tracker_synthetic(reg);
  mh_register_processor_fusion(reg);
  ASSERT_TRUE(reg.decorate_tracker);
  auto log = std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::null_sink_mt>());
  hub::Hub hub(reg, hub::HubOptions{}, core::FactoryEnv{}, log);

  CalibrationSession session({.reference = 1, .target = 2, .seconds = 4.0});
  hub.add_output(hub::OutputConfig{.type = "calibration"}, session.make_output());
  auto fused = std::make_unique<Collect>(50);
  Collect* fused_out = fused.get();
  hub.add_output(hub::OutputConfig{.type = "test"}, std::move(fused));
  auto starts = std::make_unique<StartTimes>(std::map<core::TrackerId, double>{{1, 120.0}, {2, 30.0}});
  StartTimes* start_times = starts.get();
  hub.add_output(hub::OutputConfig{.type = "test"}, std::move(starts));

  const nlohmann::json people = {{"people", 1}, {"motion", "walk"}, {"seed", 3}};
  hub::TrackerConfig a{.id = 1, .type = "synthetic", .params = people};
  a.params["rate"] = 120.0;
  hub::TrackerConfig b{.id = 2, .type = "synthetic", .params = people};
  b.params["rate"] = 30.0;
  b.simulate = {{"noise_position", 0.02}, {"latency", 0.06}, {"position", {1.0, 0.5, -2.0}}, {"rotation", {0.0, 120.0, 0.0}}};
  hub.add_tracker(a);
  hub.add_tracker(b);
  hub.start();
  session.start();
  ASSERT_TRUE(wait_until([&] { return session.complete(); }, std::chrono::seconds(20)));
  session.stop_collecting();
  const auto r = session.solve();
  ASSERT_TRUE(r.solved) << r.to_json().dump(2);
  EXPECT_LE(testing::rotation_error_deg(r.rotation, core::quat_from_euler_xyz_deg({0, 120, 0})), 0.5) << r.to_json().dump(2);
  EXPECT_LE((r.translation - Eigen::Vector3d(1.0, 0.5, -2.0)).norm(), 0.01) << r.to_json().dump(2);
  // 60 ms of simulated latency plus however much later tracker 2's thread started.
  EXPECT_NEAR(r.time_offset, 0.06 + start_times->skew_s(1, 2), 0.005) << r.to_json().dump(2);
  EXPECT_GT(session.progress().target_samples, 90u);

  hub.set_transform(2, session.transform_to_apply(core::TransformSpec{}, 0.0));
  hub::TrackerConfig g{.id = 50, .type = "fusion"};
  g.params = {{"members", {1, 2}}, {"rate", 90.0}, {"time_offsets", {{"2", r.time_offset}}}};
  hub.add_processor(g);
  ASSERT_TRUE(wait_until([&] { return fused_out->frames() >= 45; }, std::chrono::seconds(10)));
  hub.stop();
  EXPECT_EQ(fused_out->max_people(), 1u);  // both members' bodies became one person
  EXPECT_EQ(fused_out->ids().size(), 1u);
}

}  // namespace
}  // namespace mh::fusion
