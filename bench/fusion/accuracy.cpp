#include "accuracy.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>
#include <stdexcept>

#include "core/math.hpp"
#include "core/time.hpp"
#include "fusion/fusion_processor.hpp"
#include "fusion/fusion_test_util.hpp"  // tests/fusion: make_stream, merge (the tests' stream stamping)
#include "trackers/bvh/bvh_mapping.hpp"
#include "trackers/bvh/bvh_parser.hpp"
#include "trackers/bvh/bvh_pose.hpp"

namespace mh::fusion::accuracy {

using core::Joint;
using testing::kT0;

namespace {
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

JointMask mask(std::initializer_list<Joint> joints) {
  JointMask m;
  for (Joint j : joints) m.set(core::index(j));
  return m;
}

// Horizontal hips speed of the truth at t, central difference over +-0.25 s (steps and
// sway average out, so it reads as walking speed).
double hips_speed(const Take& take, double t) {
  const double h = 0.25;
  const double t0 = std::max(0.0, t - h), t1 = std::min(take.duration(), t + h);
  if (t1 - t0 < 1e-6) return 0.0;
  core::Skeleton a, b;
  take.sample(t0, a);
  take.sample(t1, b);
  Eigen::Vector3f d = b[Joint::Hips].position - a[Joint::Hips].position;
  d.y() = 0;
  return d.norm() / (t1 - t0);
}
}  // namespace

void Take::sample(double t, core::Skeleton& out) const {
  if (frames.empty()) throw std::logic_error("empty take");
  const double x = std::clamp(t / frame_time, 0.0, static_cast<double>(frames.size() - 1));
  const auto k = std::min(static_cast<std::size_t>(x), frames.size() - 1);
  const std::size_t k1 = std::min(k + 1, frames.size() - 1);
  const float a = static_cast<float>(x - static_cast<double>(k));
  const auto& s0 = frames[k];
  const auto& s1 = frames[k1];
  out = s0;
  for (std::size_t j = 0; j < core::kJointCount; ++j) {
    auto& o = out.joints[j];
    o.position = (1.0f - a) * s0.joints[j].position + a * s1.joints[j].position;
    o.rotation = s0.joints[j].rotation.slerp(a, s1.joints[j].rotation).normalized();
    o.confidence = std::min(s0.joints[j].confidence, s1.joints[j].confidence);
  }
}

Take load_take(const std::string& path, const std::string& name, double start, double seconds, bool z_up) {
  namespace bvh = trackers::bvh;
  const bvh::BvhMotion m = bvh::load_file(path);
  Take t;
  t.name = name;
  t.file = path;
  t.frame_time = m.frame_time;
  const bvh::JointMapping map = bvh::build_mapping(m, "auto", {});
  t.mapping_table = map.table;
  bvh::PoseOptions opt;  // the tracker's defaults: Y up, zero-pose rest, scale guessed
  if (z_up) opt.up = bvh::UpAxis::Z;
  const bvh::ScaleGuess g = bvh::guess_units(m, map, opt);  // as the tracker guesses with scale = 0
  if (!g.recognised) throw std::runtime_error(path + ": cannot tell the units from the figure's height");
  opt.scale = g.scale;
  t.scale = g.scale;
  t.scale_unit = g.unit;
  bvh::SkeletonBuilder builder(m, map, opt);
  const auto first = static_cast<std::size_t>(std::llround(start / m.frame_time));
  std::size_t last = m.frame_count;
  if (seconds > 0) last = std::min(last, first + static_cast<std::size_t>(std::llround(seconds / m.frame_time)) + 1);
  if (first + 2 > last) throw std::runtime_error(path + ": slice is empty");
  t.frames.resize(last - first);
  t.present.set();
  core::BoneAgreementMeter built, streamed;
  for (std::size_t k = first; k < last; ++k) {
    core::Skeleton& s = t.frames[k - first];
    builder.build(k, s);
    built.add(s);
    core::align_rotations_to_bones(s);  // as Hub::process streams it
    streamed.add(s);
    for (std::size_t j = 0; j < core::kJointCount; ++j)
      if (s.joints[j].confidence == core::Confidence::None) t.present.reset(j);
  }
  t.bones_built = built.summary();
  t.bones_streamed = streamed.summary();
  return t;
}

MotionSummary summarise(const Take& take) {
  MotionSummary s;
  s.seconds = take.duration();
  std::array<bool, 12> bins{};
  const double dt = 0.1;
  std::size_t walking = 0, n = 0;
  core::Skeleton prev, cur;
  take.sample(0.0, prev);
  for (double t = dt; t <= take.duration(); t += dt) {
    take.sample(t, cur);
    Eigen::Vector3f d = cur[Joint::Hips].position - prev[Joint::Hips].position;
    d.y() = 0;
    s.path_m += d.norm();
    const double v = hips_speed(take, t);
    if (v >= kWalkMin && v <= kWalkMax) ++walking;
    ++n;
    const Eigen::Vector3f f = cur[Joint::Hips].rotation * Eigen::Vector3f::UnitZ();
    const double h = std::atan2(f.x(), f.z()) * kRadToDeg;
    bins[static_cast<std::size_t>(std::clamp((h + 180.0) / 30.0, 0.0, 11.999))] = true;
    prev = cur;
  }
  s.mean_speed = s.seconds > 0 ? s.path_m / s.seconds : 0.0;
  s.walking_fraction = n ? static_cast<double>(walking) / static_cast<double>(n) : 0.0;
  s.heading_range_deg = 30.0 * static_cast<double>(std::count(bins.begin(), bins.end(), true));
  return s;
}

JointMask torso() {
  return mask({Joint::Hips, Joint::Spine, Joint::Chest, Joint::Neck, Joint::ShoulderL, Joint::ShoulderR, Joint::UplegL,
               Joint::UplegR});
}
JointMask head() { return mask({Joint::Head}); }
JointMask hands() { return mask({Joint::HandL, Joint::HandR}); }
JointMask feet() { return mask({Joint::FootL, Joint::FootR, Joint::ToeL, Joint::ToeR}); }
JointMask head_and_hands() { return head() | hands(); }

void JointErrors::add(const core::Skeleton& s, const core::Skeleton& truth) {
  for (std::size_t j = 0; j < core::kJointCount; ++j) {
    if (s.joints[j].confidence == core::Confidence::None || truth.joints[j].confidence == core::Confidence::None)
      continue;
    sum[j] += (s.joints[j].position - truth.joints[j].position).norm();
    ++n[j];
  }
}

double JointErrors::mean(const JointMask& m) const {
  double e = 0;
  std::size_t c = 0;
  for (std::size_t j = 0; j < core::kJointCount; ++j) {
    if (!m.test(j)) continue;
    e += sum[j];
    c += n[j];
  }
  return c ? e / static_cast<double>(c) : NAN;
}

std::size_t JointErrors::samples() const {
  std::size_t c = 0;
  for (auto v : n) c += v;
  return c;
}

Member kinect_like(core::TrackerId id, std::uint64_t seed, double bias) {
  Member m;
  m.tracker = id;
  m.type = "azure-kinect";
  m.rate = 30.0;
  m.start = 0.011;  // its sample grid is not the reference's
  m.sim.noise_position = 0.02;
  m.sim.bias = bias;
  m.sim.latency = 0.060;
  m.sim.frame.position = {1.8, 0.9, -3.2};
  m.sim.frame.rotation_deg = {4.0, 145.0, -3.0};
  m.sim.clock_offset = 3.7;  // its own clock; calibration works on hub receive times
  m.sim.seed = seed;
  m.source_id = 100;
  return m;
}

Member marker_like(core::TrackerId id, std::uint64_t seed) {
  Member m;
  m.tracker = id;
  m.type = "natnet";
  m.rate = 120.0;
  m.sim.noise_position = 0.003;
  m.sim.latency = 0.005;
  m.sim.seed = seed;
  m.source_id = 0;
  return m;
}

std::vector<core::Frame> stream(const Take& take, const Member& m) {
  testing::StreamSpec spec;
  spec.tracker = m.tracker;
  spec.rate = m.rate;
  spec.latency = m.sim.latency;
  spec.sim = m.sim;
  spec.source_id_base = m.source_id;
  spec.start = m.start;
  const testing::Truth truth = [&take](double t, int, core::Skeleton& s) {
    if (t > take.duration()) return false;
    take.sample(t, s);
    return true;
  };
  auto frames = testing::make_stream(truth, 1, take.duration() - m.start, spec);
  frames.erase(std::remove_if(frames.begin(), frames.end(), [](const core::Frame& f) { return f.skeleton_count == 0; }),
               frames.end());
  return frames;
}

double sample_time(const core::Frame& f, const Member& m) { return (f.receive_time_ns - kT0) * 1e-9 - m.sim.latency; }

CalibrationRow calibrate(const Take& take, const Member& reference, const Member& target,
                         const std::vector<core::Frame>& ref_frames, const std::vector<core::Frame>& tgt_frames,
                         double seconds) {
  (void)take;
  CalibrationSession::Options o;
  o.reference = reference.tracker;
  o.target = target.tracker;
  o.seconds = seconds;
  CalibrationSession session(o);
  const auto out = session.make_output();
  session.start();
  // In receive order, as the hub thread delivers them: the reference in hub space (its
  // transform is the identity), the target raw.
  std::size_t i = 0, k = 0;
  while (i < ref_frames.size() || k < tgt_frames.size()) {
    const bool ref_next = k >= tgt_frames.size() ||
                          (i < ref_frames.size() && ref_frames[i].receive_time_ns <= tgt_frames[k].receive_time_ns);
    const core::Frame& f = ref_next ? ref_frames[i++] : tgt_frames[k++];
    if (sample_time(f, ref_next ? reference : target) >= seconds) continue;
    if (ref_next)
      out->on_frame(f);
    else
      out->on_raw_frame(f);
  }
  session.stop_collecting();
  CalibrationRow r;
  r.seconds = seconds;
  r.bias = target.sim.bias;
  r.result = session.solve();
  r.rotation_error_deg =
      r.result.rotation.angularDistance(core::quat_from_euler_xyz_deg(target.sim.frame.rotation_deg)) * kRadToDeg;
  r.translation_error_mm = (r.result.translation - target.sim.frame.position).norm() * 1e3;
  r.offset_error_ms = (r.result.time_offset - (target.sim.latency - reference.sim.latency)) * 1e3;
  return r;
}

FusionRun fuse(const Take& take, const Member& a, const Member& b, double calib_seconds,
               const nlohmann::json& extra_config) {
  if (!(a.sim.frame.position.isZero() && a.sim.frame.rotation_deg.isZero()))
    throw std::invalid_argument("member a defines hub space: it must have no own frame");
  const auto fa = stream(take, a);
  auto fb = stream(take, b);
  FusionRun r;
  r.calibration = calibrate(take, a, b, fa, fb, calib_seconds);
  if (!r.calibration.result.solved) return r;
  // From now on the hub applies b's calibrated transform to every frame of b.
  const core::RigidTransform T(r.calibration.result.transform());
  for (auto& f : fb)
    for (std::uint8_t i = 0; i < f.skeleton_count; ++i) T.apply(f.skeletons[i]);
  // Hub::process aligns every member skeleton after its transform, before fusion sees it.
  auto align_all = [](std::vector<core::Frame>& frames) {
    for (auto& f : frames)
      for (std::uint8_t i = 0; i < f.skeleton_count; ++i) core::align_rotations_to_bones(f.skeletons[i]);
  };
  auto fa_hub = fa;
  align_all(fa_hub);
  align_all(fb);

  // The fusion group as `motionhub calibrate --apply` leaves it: types and b's offset.
  nlohmann::json cfg = {{"members", {a.tracker, b.tracker}},
                        {"member_types", {{std::to_string(a.tracker), a.type}, {std::to_string(b.tracker), b.type}}},
                        {"time_offsets", {{std::to_string(b.tracker), r.calibration.result.time_offset}}}};
  for (auto it = extra_config.begin(); it != extra_config.end(); ++it) cfg[it.key()] = it.value();
  if (auto err = core::validate_params(fusion_param_specs(), cfg))
    throw std::invalid_argument("fusion config: " + err->key + ": " + err->message);
  FusionProcessor proc(parse_fusion_config(cfg, testing::builtin_accuracy()));

  core::Skeleton gt;
  for (const auto& f : fa) {
    const double t = sample_time(f, a);
    if (t < calib_seconds) continue;
    take.sample(t, gt);
    r.member[0].add(f.skeletons[0], gt);
  }
  for (const auto& f : fb) {
    const double t = sample_time(f, b);
    if (t < calib_seconds) continue;
    take.sample(t, gt);
    r.member[1].add(f.skeletons[0], gt);
  }

  std::vector<double> cost_us;
  cost_us.reserve(fa.size() + fb.size());
  std::set<std::uint64_t> ids;
  std::array<core::Frame, 1> out;
  // Each member's newest frame so far: what a user of that tracker alone has at that moment.
  std::array<const core::Frame*, 2> newest{};
  core::BoneAgreementMeter fused_made, fused_streamed;
  const auto merged = testing::merge({fa_hub, fb});
  for (const auto& f : merged) {
    newest[f.tracker_id == a.tracker ? 0 : 1] = &f;
    std::int64_t next_due = 0;
    const auto c0 = std::chrono::steady_clock::now();
    proc.on_frame(f);
    const std::size_t n = proc.poll(f.receive_time_ns, out, next_due);
    const auto c1 = std::chrono::steady_clock::now();
    if (n == 0) continue;
    const core::Frame& o = out[0];
    if (o.skeleton_count > 0) cost_us.push_back(std::chrono::duration<double, std::micro>(c1 - c0).count() / o.skeleton_count);
    // Output times are on a's clock (a's offset is 0): receive time of a frame sampled then.
    const double t = (o.source_time_ns - kT0) * 1e-9 - a.sim.latency;
    if (t < calib_seconds || t > take.duration()) continue;
    take.sample(t, gt);
    for (std::uint8_t i = 0; i < o.skeleton_count; ++i) {
      ids.insert(o.skeletons[i].source_id);
      r.fused.add(o.skeletons[i], gt);
      core::Skeleton streamed = o.skeletons[i];
      fused_made.add(streamed);
      core::align_rotations_to_bones(streamed);  // fused frames pass Hub::process too
      fused_streamed.add(streamed);
    }
    for (std::size_t m = 0; m < 2; ++m)
      if (newest[m]) r.member_now[m].add(newest[m]->skeletons[0], gt);
    ++r.outputs;
  }
  r.persons = ids.size();
  r.fused_bones_made = fused_made.summary();
  r.fused_bones_streamed = fused_streamed.summary();
  if (!cost_us.empty()) {
    std::nth_element(cost_us.begin(), cost_us.begin() + cost_us.size() / 2, cost_us.end());
    r.fuse_us_median = cost_us[cost_us.size() / 2];
  }
  return r;
}

namespace {
// Mean |acceleration| (second difference) over consecutive walking frames, all joints the
// take has. `pos[k][j]`, times `t` uniform within a run of consecutive indices.
double mean_abs_acceleration(const std::vector<std::array<Eigen::Vector3f, core::kJointCount>>& pos,
                             const std::vector<double>& t, const std::vector<bool>& use, const JointMask& joints) {
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t k = 1; k + 1 < pos.size(); ++k) {
    if (!use[k - 1] || !use[k] || !use[k + 1]) continue;
    const double h0 = t[k] - t[k - 1], h1 = t[k + 1] - t[k];
    for (std::size_t j = 0; j < core::kJointCount; ++j) {
      if (!joints.test(j)) continue;
      // Non-uniform second difference (uniform here, but exact either way).
      const Eigen::Vector3d v1 = (pos[k + 1][j] - pos[k][j]).cast<double>() / h1;
      const Eigen::Vector3d v0 = (pos[k][j] - pos[k - 1][j]).cast<double>() / h0;
      sum += ((v1 - v0) / (0.5 * (h0 + h1))).norm();
      ++n;
    }
  }
  return n ? sum / static_cast<double>(n) : NAN;
}

// The shift s (s) minimising the mean joint error of the stream against truth(t - s):
// how far behind the truth the stream runs. 1 ms grid over [-100, 300] ms.
double best_shift(const Take& take, const std::vector<std::array<Eigen::Vector3f, core::kJointCount>>& pos,
                  const std::vector<double>& t, const std::vector<bool>& use, const JointMask& joints) {
  double best = 0, best_e = INFINITY;
  core::Skeleton gt;
  for (int ms = -100; ms <= 300; ++ms) {
    const double s = ms * 1e-3;
    double e = 0;
    std::size_t n = 0;
    for (std::size_t k = 0; k < pos.size(); ++k) {
      if (!use[k]) continue;
      take.sample(t[k] - s, gt);
      for (std::size_t j = 0; j < core::kJointCount; ++j) {
        if (!joints.test(j)) continue;
        e += (pos[k][j] - gt.joints[j].position).norm();
        ++n;
      }
    }
    if (n && e / n < best_e) {
      best_e = e / n;
      best = s;
    }
  }
  return best;
}
}  // namespace

FilterRun filter_run(const Take& take, const Member& m, const nlohmann::json& filter) {
  // Its own frame does not matter for jitter and lag, but positions are compared with the
  // truth in world space.
  if (!(m.sim.frame.position.isZero() && m.sim.frame.rotation_deg.isZero()))
    throw std::invalid_argument("filter_run: use a member without an own frame");
  const auto raw = stream(take, m);
  // [tracker.filter] as the user writes it, parsed by the same function the hub uses.
  SkeletonFilter f(parse_filter(filter, "filter"));
  const std::size_t n = raw.size();
  std::vector<std::array<Eigen::Vector3f, core::kJointCount>> p_raw(n), p_filt(n), p_truth(n);
  std::vector<double> t(n);
  std::vector<bool> use(n);
  core::Skeleton gt;
  FilterRun r;
  JointErrors e_raw, e_filt;
  for (std::size_t k = 0; k < n; ++k) {
    core::Frame q = raw[k];
    f.apply(q);  // as StagedTracker: after the simulate stage, on the frame's timestamps
    t[k] = sample_time(raw[k], m);
    take.sample(t[k], gt);
    const double v = hips_speed(take, t[k]);
    // Walking frames, after the filter's first second (its start-up is not steady state).
    use[k] = v >= kWalkMin && v <= kWalkMax && t[k] >= m.start + 1.0;
    for (std::size_t j = 0; j < core::kJointCount; ++j) {
      p_raw[k][j] = raw[k].skeletons[0].joints[j].position;
      p_filt[k][j] = q.skeletons[0].joints[j].position;
      p_truth[k][j] = gt.joints[j].position;
    }
    if (use[k]) {
      e_raw.add(raw[k].skeletons[0], gt);
      e_filt.add(q.skeletons[0], gt);
      ++r.frames;
    }
  }
  const JointMask joints = take.present;
  r.jitter_truth = mean_abs_acceleration(p_truth, t, use, joints);
  r.jitter_raw = mean_abs_acceleration(p_raw, t, use, joints);
  r.jitter_filtered = mean_abs_acceleration(p_filt, t, use, joints);
  r.lag_raw_ms = best_shift(take, p_raw, t, use, joints) * 1e3;
  r.lag_filtered_ms = best_shift(take, p_filt, t, use, joints) * 1e3;
  r.mpjpe_raw = e_raw.mpjpe();
  r.mpjpe_filtered = e_filt.mpjpe();
  r.frame_ms = 1e3 / m.rate;
  return r;
}

}  // namespace mh::fusion::accuracy
