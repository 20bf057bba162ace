// Fusion: weighting, quaternion averaging against known answers, missing joints, bone
// lengths, latency compensation, noise reduction, the processor's rate and its config.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "fusion/fusion.hpp"
#include "fusion/fusion_processor.hpp"
#include "fusion_test_util.hpp"

namespace mh::fusion {
namespace {

using core::Joint;
using testing::kT0;
using testing::make_stream;
using testing::merge;
using testing::mpjpe;
using testing::scene_truth;
using testing::StreamSpec;
using trackers::synthetic::Motion;
using trackers::synthetic::Scene;
using trackers::synthetic::SceneConfig;

Eigen::Quaternionf about_y(double deg) {
  return Eigen::Quaternionf(Eigen::AngleAxisf(static_cast<float>(deg * M_PI / 180.0), Eigen::Vector3f::UnitY()));
}

TEST(QuaternionAverage, EqualWeightsGiveTheMidpoint) {
  const Eigen::Quaternionf q[] = {about_y(0), about_y(90)};
  const float w[] = {1, 1};
  EXPECT_LT(average_quaternions(q, w, 2).angularDistance(about_y(45)), 1e-5);
}

TEST(QuaternionAverage, IsBlindToTheSignOfEachInput) {
  Eigen::Quaternionf q[] = {about_y(10), about_y(50), about_y(30)};
  q[1].coeffs() = -q[1].coeffs();
  const float w[] = {1, 1, 1};
  EXPECT_LT(average_quaternions(q, w, 3).angularDistance(about_y(30)), 1e-4);
}

TEST(QuaternionAverage, UnequalWeightsMatchTheClosedFormForTwoRotations) {
  // For two unit 4-vectors at angle phi, the top eigenvector of w1 q1q1' + w2 q2q2' lies at
  // angle a from q1 with tan(2a) = w2 sin(2 phi) / (w1 + w2 cos(2 phi)).
  const Eigen::Quaternionf q[] = {about_y(0), about_y(80)};
  const float w[] = {3, 1};
  const double phi = 40.0 * M_PI / 180.0;  // 4-vector angle = half the rotation angle
  const double a = 0.5 * std::atan2(1.0 * std::sin(2 * phi), 3.0 + 1.0 * std::cos(2 * phi));
  const double expected_deg = 2.0 * a * 180.0 / M_PI;
  const auto r = average_quaternions(q, w, 2);
  EXPECT_NEAR(r.angularDistance(about_y(0)) * 180.0 / M_PI, expected_deg, 1e-3);
  EXPECT_LT(r.angularDistance(about_y(expected_deg)), 1e-4);
}

// A still T-pose skeleton for hand-made frames.
core::Skeleton tpose(std::uint16_t id = 0) {
  const auto d = core::BodyDimensions::from_height(1.75f);
  core::Skeleton s = core::forward_kinematics(d, core::poses::tpose(d));
  s.id = id;
  return s;
}

core::Frame frame_of(core::TrackerId tracker, double t, const core::Skeleton& s) {
  core::Frame f;
  f.tracker_id = tracker;
  f.receive_time_ns = kT0 + core::seconds_to_ns(t);
  *f.add_skeleton() = s;
  return f;
}

FusionConfig two_members(float acc1, float acc2) {
  FusionConfig c;
  c.members = {MemberConfig{.id = 1}, MemberConfig{.id = 2}};
  c.members[0].accuracy.position.fill(acc1);
  c.members[0].accuracy.rotation.fill(acc1);
  c.members[1].accuracy.position.fill(acc2);
  c.members[1].accuracy.rotation.fill(acc2);
  c.bone_lengths = false;
  return c;
}

TEST(Fusion, PositionsAreMeansWeightedByConfidenceTimesAccuracy) {
  FusionEngine e(two_members(1.0f, 3.0f));
  const core::Skeleton truth = tpose();
  core::Skeleton b = truth;
  for (auto& j : b.joints) j.position.x() += 0.1f;
  b[Joint::Head].confidence = core::Confidence::Low;  // 0.25 x 3 = 0.75 against 1
  core::Frame out;
  for (int k = 0; k < 3; ++k) {
    e.add_frame(frame_of(1, k * 0.01, truth));
    e.add_frame(frame_of(2, k * 0.01, b));
    ASSERT_TRUE(e.fuse(e.latest_time_ns(), out));
  }
  ASSERT_EQ(out.skeleton_count, 1);
  const auto& s = out.skeletons[0];
  EXPECT_NEAR(s[Joint::Hips].position.x() - truth[Joint::Hips].position.x(), 0.075, 1e-5);
  EXPECT_NEAR(s[Joint::Head].position.x() - truth[Joint::Head].position.x(), 0.1 * 0.75 / 1.75, 1e-5);
  EXPECT_EQ(s[Joint::Head].confidence, core::Confidence::High);
}

TEST(Fusion, RotationsAreWeightedQuaternionAverages) {
  FusionEngine e(two_members(1.0f, 1.0f));
  core::Skeleton a = tpose(), b = tpose();
  for (auto& j : b.joints) j.rotation = about_y(60);
  core::Frame out;
  e.add_frame(frame_of(1, 0, a));
  e.add_frame(frame_of(2, 0, b));
  ASSERT_TRUE(e.fuse(e.latest_time_ns(), out));
  EXPECT_LT(out.skeletons[0][Joint::ArmL].rotation.angularDistance(about_y(30)), 1e-4);
}

TEST(Fusion, AJointOneMemberLacksComesFromTheOther) {
  FusionEngine e(two_members(1.0f, 1.0f));
  const core::Skeleton truth = tpose();
  core::Skeleton a = truth, b = truth;
  a[Joint::HandL].confidence = core::Confidence::None;
  a[Joint::HandL].position = Eigen::Vector3f(9, 9, 9);
  b[Joint::HandL].position.y() += 0.05f;
  core::Frame out;
  e.add_frame(frame_of(1, 0, a));
  e.add_frame(frame_of(2, 0, b));
  ASSERT_TRUE(e.fuse(e.latest_time_ns(), out));
  EXPECT_LT((out.skeletons[0][Joint::HandL].position - b[Joint::HandL].position).norm(), 1e-5);
}

TEST(Fusion, AJointNobodySeesIsFilledFromItsParentWithTheLearntOffset) {
  FusionConfig c;
  c.members = {MemberConfig{.id = 1}};
  c.members[0].accuracy = default_accuracy("", {});
  FusionEngine e(c);
  Scene scene(SceneConfig{.people = 1, .seed = 8, .motion = Motion::Walk});
  StreamSpec s;
  s.rate = 60;
  auto frames = make_stream(scene_truth(scene), 1, 4.0, s);
  core::Frame out;
  double err = 0;
  int n = 0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    if (k >= 120) frames[k].skeletons[0][Joint::HandR].confidence = core::Confidence::None;
    e.add_frame(frames[k]);
    ASSERT_TRUE(e.fuse(e.latest_time_ns(), out));
    if (k < 120) continue;
    const auto& hand = out.skeletons[0][Joint::HandR];
    EXPECT_EQ(hand.confidence, core::Confidence::Low);
    core::Skeleton t;
    scene.sample(k / 60.0, 0, t);
    err += (hand.position - t[Joint::HandR].position).norm();
    ++n;
  }
  // The hand is rigid on the forearm in the body model, so the learnt offset is exact.
  EXPECT_LT(err / n, 0.01);
}

TEST(Fusion, BoneLengthsOfANoisyMemberAreHeldNearTheirRunningEstimate) {
  Scene scene(SceneConfig{.people = 1, .seed = 8, .motion = Motion::Walk});
  StreamSpec s;
  s.rate = 30;
  s.sim.noise_position = 0.02;
  const auto frames = make_stream(scene_truth(scene), 1, 8.0, s);
  FusionConfig c;
  c.members = {MemberConfig{.id = 1}};
  c.members[0].accuracy = default_accuracy("", {});
  FusionEngine e(c);
  core::Frame out;
  auto len = [](const core::Skeleton& k) { return (k[Joint::ForearmL].position - k[Joint::ArmL].position).norm(); };
  double in_sum = 0, in_sq = 0, out_sum = 0, out_sq = 0;
  int n = 0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    e.add_frame(frames[k]);
    ASSERT_TRUE(e.fuse(e.latest_time_ns(), out));
    if (k < 60) continue;
    const double li = len(frames[k].skeletons[0]), lo = len(out.skeletons[0]);
    in_sum += li;
    in_sq += li * li;
    out_sum += lo;
    out_sq += lo * lo;
    ++n;
  }
  const double in_sd = std::sqrt(in_sq / n - (in_sum / n) * (in_sum / n));
  const double out_sd = std::sqrt(out_sq / n - (out_sum / n) * (out_sum / n));
  EXPECT_LT(out_sd, 0.2 * in_sd);
  EXPECT_NEAR(out_sum / n, scene.dimensions(0).upper_arm, 0.01);
}

// MPJPE of the fused skeleton against the truth at the fused output time.
double fused_mpjpe(FusionEngine& e, const std::vector<core::Frame>& merged, const testing::Truth& truth,
                   double truth_shift = 0.0, double skip_s = 0.5) {
  core::Frame out;
  double sum = 0;
  int n = 0;
  for (const auto& f : merged) {
    e.add_frame(f);
    if (!e.fuse(e.latest_time_ns(), out)) continue;
    const double t = (out.source_time_ns - kT0) * 1e-9 - truth_shift;
    if (t < skip_s) continue;
    core::Skeleton gt;
    truth(t, 0, gt);
    sum += mpjpe(out.skeletons[0], gt);
    ++n;
  }
  return n ? sum / n : 1e9;
}

double member_mpjpe(const std::vector<core::Frame>& frames, const testing::Truth& truth, double rate) {
  double sum = 0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    core::Skeleton gt;
    truth(k / rate, 0, gt);
    sum += mpjpe(frames[k].skeletons[0], gt);
  }
  return sum / frames.size();
}

TEST(Fusion, TwoMembersWithEqualNoiseFuseToAtMostThreeQuartersOfOnesError) {
  Scene scene(SceneConfig{.people = 1, .seed = 8, .motion = Motion::Walk});
  StreamSpec a;
  a.tracker = 1;
  a.rate = 60;
  a.sim.noise_position = 0.02;
  a.sim.seed = 1;
  StreamSpec b = a;
  b.tracker = 2;
  b.sim.seed = 2;
  const auto fa = make_stream(scene_truth(scene), 1, 6.0, a);
  const auto fb = make_stream(scene_truth(scene), 1, 6.0, b);
  FusionConfig c = two_members(1.0f, 1.0f);
  c.bone_lengths = false;  // the claim is about averaging alone
  FusionEngine e(c);
  const double single = member_mpjpe(fa, scene_truth(scene), 60);
  const double fused = fused_mpjpe(e, merge({fa, fb}), scene_truth(scene));
  EXPECT_LE(fused, 0.75 * single) << "single " << single << " fused " << fused;
}

TEST(Fusion, TimeOffsetOfALateMemberIsCompensated) {
  Scene scene(SceneConfig{.people = 1, .seed = 8, .motion = Motion::Walk});
  StreamSpec s;
  s.rate = 30;
  s.latency = 0.1;
  const auto frames = make_stream(scene_truth(scene), 1, 4.0, s);
  auto run = [&](double offset) {
    FusionConfig c;
    c.members = {MemberConfig{.id = 1, .time_offset = offset}};
    c.members[0].accuracy = default_accuracy("", {});
    FusionEngine e(c);
    return fused_mpjpe(e, frames, scene_truth(scene));
  };
  EXPECT_LT(run(0.1), 0.005);
  EXPECT_GT(run(0.0), 0.05);  // 100 ms of walking
}

// A depth camera 55 ms later than a marker head-and-hands set: at the markers' time the
// camera is predicted, and following the markers' motion over that interval beats
// extrapolating the camera's own noisy track (the scene walks, turns, waves and sits).
struct LateMemberRun {
  double torso = 0, all = 0;
  std::vector<core::Frame> outputs;
};
LateMemberRun late_member_run(bool transfer, bool equal_members) {
  Scene scene(SceneConfig{.people = 1, .seed = 17, .motion = Motion::Mixed});
  StreamSpec m;
  m.tracker = 1;
  m.rate = 120;
  m.latency = 0.005;
  m.sim.noise_position = 0.003;
  m.sim.seed = 1;
  m.sim.joints.reset();
  for (Joint j : {Joint::Head, Joint::HandL, Joint::HandR}) m.sim.joints.set(core::index(j));
  StreamSpec k;
  k.tracker = 2;
  k.rate = 30;
  k.latency = 0.06;
  k.start = 0.011;
  k.sim.noise_position = 0.02;
  k.sim.seed = 2;
  if (equal_members) m = k, m.tracker = 1, m.sim.seed = 3, m.start = 0.027;
  const auto frames = merge({make_stream(scene_truth(scene), 1, 12.0, m), make_stream(scene_truth(scene), 1, 12.0, k)});
  FusionConfig c;
  c.members = {MemberConfig{.id = 1, .type = equal_members ? "azure-kinect" : "natnet"},
               MemberConfig{.id = 2, .type = "azure-kinect", .time_offset = k.latency - m.latency}};
  for (auto& mc : c.members) mc.accuracy = default_accuracy(mc.type, testing::builtin_accuracy());
  c.transfer_motion = transfer;
  FusionEngine e(c);
  std::bitset<core::kJointCount> torso;
  for (Joint j : {Joint::Hips, Joint::Spine, Joint::Chest, Joint::Neck}) torso.set(core::index(j));
  LateMemberRun r;
  core::Frame out;
  int n = 0;
  for (const auto& f : frames) {
    e.add_frame(f);
    if (!e.fuse(e.latest_time_ns(), out)) continue;
    r.outputs.push_back(out);
    const double t = (out.source_time_ns - kT0) * 1e-9 - m.latency;
    if (t < 1.0) continue;
    core::Skeleton gt;
    scene.sample(t, 0, gt);
    r.torso += mpjpe(out.skeletons[0], gt, &torso);
    r.all += mpjpe(out.skeletons[0], gt);
    ++n;
  }
  r.torso /= n;
  r.all /= n;
  return r;
}

TEST(Fusion, ALateMemberFollowsAMorePreciseMembersMotionInsteadOfExtrapolatingAlone) {
  const auto on = late_member_run(true, false), off = late_member_run(false, false);
  std::printf("[ figures  ] late depth camera + marker head/hands: torso %.1f mm extrapolated, %.1f mm following the "
              "markers; all joints %.1f / %.1f mm\n",
              off.torso * 1e3, on.torso * 1e3, off.all * 1e3, on.all * 1e3);
  EXPECT_LT(on.torso, 0.85 * off.torso);
  EXPECT_LT(on.all, off.all);
}

TEST(Fusion, AMemberNoMoreAccurateThanTheLateOneIsNotFollowed) {
  const auto on = late_member_run(true, true), off = late_member_run(false, true);
  ASSERT_EQ(on.outputs.size(), off.outputs.size());
  for (std::size_t i = 0; i < on.outputs.size(); ++i)
    for (std::size_t j = 0; j < core::kJointCount; ++j)
      ASSERT_EQ(on.outputs[i].skeletons[0].joints[j].position, off.outputs[i].skeletons[0].joints[j].position)
          << "output " << i << " joint " << j;
}

TEST(FusionConfig, TransferMotionIsOnByDefaultAndCanBeSwitchedOff) {
  nlohmann::json p = {{"members", {1, 2}}};
  ASSERT_FALSE(core::validate_params(fusion_param_specs(), p));
  EXPECT_TRUE(parse_fusion_config(p).transfer_motion);
  p["transfer_motion"] = false;
  EXPECT_FALSE(parse_fusion_config(p).transfer_motion);
}

TEST(FusionProcessor, FixedRateEmitsOnTheTickAndAsksToBeCalledAgain) {
  FusionConfig c = two_members(1, 1);
  c.rate = 100;
  FusionProcessor p(c);
  std::vector<core::Frame> buf(4);
  std::int64_t due = 0;
  EXPECT_EQ(p.poll(kT0, buf, due), 0u);  // no data yet; the tick grid starts here
  EXPECT_EQ(due, kT0 + 10'000'000);
  p.on_frame(frame_of(1, 0.0, tpose()));
  EXPECT_EQ(p.poll(kT0 + 5'000'000, buf, due), 0u);  // between ticks
  EXPECT_EQ(due, kT0 + 10'000'000);
  EXPECT_EQ(p.poll(kT0 + 10'000'000, buf, due), 1u);
  EXPECT_EQ(due, kT0 + 20'000'000);
  EXPECT_EQ(p.poll(kT0 + 20'000'000, buf, due), 1u);  // repeats at the rate without new data
  EXPECT_EQ(buf[0].skeletons[0].source_id, 1u);  // the fused person id
}

TEST(FusionProcessor, AsDataArrivesEmitsOncePerNewBatch) {
  FusionProcessor p(two_members(1, 1));
  std::vector<core::Frame> buf(4);
  std::int64_t due = 0;
  p.on_frame(frame_of(1, 0.0, tpose()));
  EXPECT_EQ(p.poll(kT0, buf, due), 1u);
  EXPECT_EQ(due, INT64_MAX);
  EXPECT_EQ(p.poll(kT0 + 1000, buf, due), 0u);
  p.on_frame(frame_of(2, 0.01, tpose()));
  EXPECT_EQ(p.poll(kT0 + 2000, buf, due), 1u);
}

std::string config_error_key(nlohmann::json params) {
  try {
    if (auto err = core::validate_params(fusion_param_specs(), params)) return err->key;
    parse_fusion_config(params);
  } catch (const core::ConfigError& e) {
    return e.key();
  }
  return "(no error)";
}

TEST(FusionConfig, ErrorsNameTheKey) {
  EXPECT_EQ(config_error_key({{"rate", 90.0}}), "members");
  EXPECT_EQ(config_error_key({{"members", {1, 1}}}), "members");
  EXPECT_EQ(config_error_key({{"members", {"a"}}}), "members");
  EXPECT_EQ(config_error_key({{"members", {1, 2}}, {"accuracy", {{"5", 1.0}}}}), "accuracy.5");
  EXPECT_EQ(config_error_key({{"members", {1, 2}}, {"accuracy", {{"1", {{"HAND_X", 1.0}}}}}}), "accuracy.1.HAND_X");
  EXPECT_EQ(config_error_key({{"members", {1, 2}}, {"time_offsets", {{"2", "late"}}}}), "time_offsets.2");
  EXPECT_EQ(config_error_key({{"members", {1, 2}}, {"filter", {{"beta", -1}}}}), "filter.beta");
  EXPECT_EQ(config_error_key({{"members", {1, 2}}, {"simulate", {{"noise_position", 2.0}}}}), "simulate.noise_position");
  EXPECT_EQ(config_error_key({{"members", {1, 2}}, {"accuracy", {{"1", {{"default", 2.0}, {"HAND_L", 5.0}}}}}}),
            "(no error)");
}

TEST(FusionConfig, MemberTypesGiveDefaultsAndTablesOverrideThem) {
  nlohmann::json p = {{"members", {1, 2}},
                      {"member_types", {{"1", "azure-kinect"}, {"2", "natnet"}}},
                      {"accuracy", {{"1", {{"HAND_L", 0.05}}}}}};
  ASSERT_FALSE(core::validate_params(fusion_param_specs(), p));
  const auto c = parse_fusion_config(p, testing::builtin_accuracy());
  const auto hand = core::index(Joint::HandR);
  EXPECT_GT(c.members[1].accuracy.position[hand], 10 * c.members[0].accuracy.position[hand]);  // markers > depth
  EXPECT_FLOAT_EQ(c.members[0].accuracy.position[core::index(Joint::HandL)], 0.05f);
}

}  // namespace
}  // namespace mh::fusion
