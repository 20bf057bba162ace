// End to end without a hub: a Kinect-like member (noise, bias, latency, own frame, 30 Hz)
// and a precise marker-like member (120 Hz) are calibrated, then fused; the fused skeleton
// beats the noisy member, and with a head-and-hands marker set the fused full body keeps
// the markers' accuracy where they are.
#include <gtest/gtest.h>

#include <cstdio>

#include "fusion/calibration.hpp"
#include "fusion/fusion.hpp"
#include "fusion_test_util.hpp"

namespace mh::fusion {
namespace {

using core::Joint;
using testing::kT0;
using testing::make_stream;
using testing::merge;
using testing::mpjpe;
using testing::samples;
using testing::scene_truth;
using testing::StreamSpec;
using trackers::synthetic::Motion;
using trackers::synthetic::Scene;
using trackers::synthetic::SceneConfig;

constexpr double kMarkerLatency = 0.005, kKinectLatency = 0.06;

struct Result {
  double kinect = 0, marker = 0, fused = 0;            // MPJPE over all joints, m
  double marker_hh = 0, fused_hh = 0;                  // head and hands
  CalibrationResult calibration;
};

std::bitset<core::kJointCount> head_and_hands() {
  std::bitset<core::kJointCount> b;
  b.set(core::index(Joint::Head));
  b.set(core::index(Joint::HandL));
  b.set(core::index(Joint::HandR));
  return b;
}

Result run(bool markers_head_and_hands_only) {
  Scene scene(SceneConfig{.people = 1, .seed = 17, .motion = Motion::Mixed});
  StreamSpec m;
  m.tracker = 1;
  m.rate = 120;
  m.latency = kMarkerLatency;
  m.sim.noise_position = 0.003;
  m.sim.seed = 1;
  if (markers_head_and_hands_only) m.sim.joints = head_and_hands();
  StreamSpec k;
  k.tracker = 2;
  k.rate = 30;
  k.latency = kKinectLatency;
  k.start = 0.011;
  k.sim.noise_position = 0.02;
  k.sim.bias = 0.01;
  k.sim.seed = 2;
  k.sim.frame.position = {0.5, 1.0, -3.0};
  k.sim.frame.rotation_deg = {3.0, 170.0, 0.0};
  k.source_id_base = 40;
  const double seconds = 16.0;
  const auto fm = make_stream(scene_truth(scene), 1, seconds, m);
  auto fk = make_stream(scene_truth(scene), 1, seconds, k);

  Result r;
  // Calibrate on the first 10 s. With head and hands only, calibration uses those joints.
  std::vector<core::Frame> cm(fm.begin(), fm.begin() + 1200), ck(fk.begin(), fk.begin() + 300);
  r.calibration = solve_calibration(samples(cm), samples(ck));
  EXPECT_TRUE(r.calibration.solved);
  const core::RigidTransform T(r.calibration.transform());
  for (auto& f : fk)
    for (std::uint8_t i = 0; i < f.skeleton_count; ++i) T.apply(f.skeletons[i]);  // as the hub does

  FusionConfig c;
  c.members = {MemberConfig{.id = 1, .type = "natnet"},
               MemberConfig{.id = 2, .type = "azure-kinect", .time_offset = r.calibration.time_offset}};
  for (auto& mc : c.members) mc.accuracy = default_accuracy(mc.type, testing::builtin_accuracy());
  FusionEngine e(c);

  // Errors over the last 6 s (not used for calibration).
  const auto hh = head_and_hands();
  auto truth_at = [&](double t) {
    core::Skeleton gt;
    scene.sample(t, 0, gt);
    return gt;
  };
  int nk = 0, nm = 0, nf = 0;
  for (std::size_t i = 300; i < fk.size(); ++i) {
    r.kinect += mpjpe(fk[i].skeletons[0], truth_at(k.start + i / k.rate));
    ++nk;
  }
  for (std::size_t i = 1200; i < fm.size(); ++i) {
    r.marker += mpjpe(fm[i].skeletons[0], truth_at(i / m.rate));
    r.marker_hh += mpjpe(fm[i].skeletons[0], truth_at(i / m.rate), &hh);
    ++nm;
  }
  core::Frame out;
  for (const auto& f : merge({fm, fk})) {
    e.add_frame(f);
    if (!e.fuse(e.latest_time_ns(), out)) continue;
    // Member times are receive times minus offsets, i.e. the marker clock (+5 ms).
    const double t = (out.source_time_ns - kT0) * 1e-9 - kMarkerLatency;
    if (t < 10.0) continue;
    EXPECT_EQ(out.skeleton_count, 1);
    const auto gt = truth_at(t);
    r.fused += mpjpe(out.skeletons[0], gt);
    r.fused_hh += mpjpe(out.skeletons[0], gt, &hh);
    ++nf;
  }
  r.kinect /= nk;
  r.marker /= nm;
  r.marker_hh /= nm;
  r.fused /= nf;
  r.fused_hh /= nf;
  std::printf("[ figures  ] markers %s: calibration %.3f deg %.1f mm offset %.1f ms | MPJPE kinect %.1f mm, markers %.1f mm "
              "(head+hands %.1f), fused %.1f mm (head+hands %.1f)\n",
              markers_head_and_hands_only ? "head+hands" : "full body",
              testing::rotation_error_deg(r.calibration.rotation, core::quat_from_euler_xyz_deg(k.sim.frame.rotation_deg)),
              (r.calibration.translation - k.sim.frame.position).norm() * 1000, r.calibration.time_offset * 1000,
              r.kinect * 1000, r.marker * 1000, r.marker_hh * 1000, r.fused * 1000, r.fused_hh * 1000);
  return r;
}

TEST(FusionIntegration, CalibratedKinectLikeAndPreciseMemberFuseBelowTheNoisyMembersError) {
  const auto r = run(false);
  EXPECT_NEAR(r.calibration.time_offset, kKinectLatency - kMarkerLatency, 0.005);
  EXPECT_LT(r.fused, r.kinect);
  EXPECT_LT(r.fused, 1.5 * r.marker);  // the precise member dominates
}

TEST(FusionIntegration, KinectBodyPlusMarkerHeadAndHandsBeatsTheKinectAndKeepsMarkerHands) {
  const auto r = run(true);
  EXPECT_LT(r.fused, r.kinect);
  EXPECT_LE(r.fused_hh, 1.2 * r.marker_hh);
}

}  // namespace
}  // namespace mh::fusion
