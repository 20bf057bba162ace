// Ground-truth streams for the fusion tests and benchmarks: people from the synthetic
// scene (Scene::sample is noise-free), degraded by the simulate stage, with timestamps
// as the hub would see them. Test-only.
#pragma once

#include <cmath>
#include <functional>
#include <vector>

#include "core/math.hpp"
#include "core/registry.hpp"
#include "fusion/calibration.hpp"
#include "fusion/fusion.hpp"
#include "fusion/simulate.hpp"
#include "trackers/synthetic/synthetic_scene.hpp"

namespace mh::fusion::testing {

inline constexpr std::int64_t kT0 = 1'000'000'000'000;  // arbitrary steady-clock origin, ns

// The accuracy profiles the built-in tracker types declare (as the hub hands them to a
// fusion group). Callers link mh_plugins.
inline AccuracyProfiles builtin_accuracy() { return core::declared_accuracy(core::builtin_registry().trackers.all()); }

struct StreamSpec {
  core::TrackerId tracker = 1;
  double rate = 30.0;
  double latency = 0.0;  // s between sample and receive time
  SimulateConfig sim;
  std::vector<int> people;         // persons of the scene this tracker sees (empty = all)
  std::uint64_t source_id_base = 0;  // body ids = base + person
  double start = 0.0;               // s
};

// Ground truth as a function: person i at time t seconds (false if absent).
using Truth = std::function<bool(double t, int person, core::Skeleton& out)>;

inline Truth scene_truth(const trackers::synthetic::Scene& scene) {
  return [&scene](double t, int i, core::Skeleton& s) { return scene.sample(t, i, s); };
}

// Frames of one tracker for `seconds`; sample time t_k = start + k / rate, receive time
// kT0 + t_k + latency. Skeletons carry source_id = base + person and hub id = person.
inline std::vector<core::Frame> make_stream(const Truth& truth, int people, double seconds, const StreamSpec& spec) {
  Degrader deg(spec.sim);
  std::vector<core::Frame> frames;
  const auto n = static_cast<std::size_t>(seconds * spec.rate);
  frames.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = spec.start + static_cast<double>(k) / spec.rate;
    core::Frame f;
    f.tracker_id = spec.tracker;
    f.sequence = k;
    for (int i = 0; i < people; ++i) {
      if (!spec.people.empty() && std::find(spec.people.begin(), spec.people.end(), i) == spec.people.end()) continue;
      core::Skeleton s;
      if (!truth(t, i, s)) continue;
      s.source_id = spec.source_id_base + static_cast<std::uint64_t>(i);
      s.id = static_cast<std::uint16_t>(i);
      *f.add_skeleton() = s;
    }
    f.receive_time_ns = kT0 + core::seconds_to_ns(t + spec.latency);
    f.source_time_ns = kT0 + core::seconds_to_ns(t);
    deg.apply(f, t);
    frames.push_back(f);
  }
  return frames;
}

inline std::vector<BodySample> samples(const std::vector<core::Frame>& frames) {
  std::vector<BodySample> out;
  for (const auto& f : frames) append_samples(f, false, out);
  return out;
}

inline double rotation_error_deg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b) * 180.0 / M_PI;
}

// Mean per-joint position error (m) of a skeleton against the truth, over joints with
// confidence above None (and within `mask` if given).
inline double mpjpe(const core::Skeleton& s, const core::Skeleton& truth, const std::bitset<core::kJointCount>* mask = nullptr) {
  double e = 0;
  int n = 0;
  for (std::size_t j = 0; j < core::kJointCount; ++j) {
    if (mask && !mask->test(j)) continue;
    if (s.joints[j].confidence == core::Confidence::None) continue;
    e += (s.joints[j].position - truth.joints[j].position).norm();
    ++n;
  }
  return n ? e / n : 0.0;
}

}  // namespace mh::fusion::testing

namespace mh::fusion::testing {

// Frames of several trackers in the order the hub would see them (receive time).
inline std::vector<core::Frame> merge(std::vector<std::vector<core::Frame>> streams) {
  std::vector<core::Frame> all;
  for (auto& s : streams) all.insert(all.end(), s.begin(), s.end());
  std::stable_sort(all.begin(), all.end(),
                   [](const core::Frame& a, const core::Frame& b) { return a.receive_time_ns < b.receive_time_ns; });
  return all;
}

// Two people walking towards each other on parallel lines `separation` apart (z = 0 and
// z = separation), passing at t = 2.5 s.
inline Truth crossing_truth(float separation) {
  return [separation](double t, int i, core::Skeleton& s) {
    const auto d = core::BodyDimensions::from_height(i == 0 ? 1.80f : 1.65f);
    const float speed = 1.2f;
    const float x = i == 0 ? -3.0f + speed * static_cast<float>(t) : 3.0f - speed * static_cast<float>(t);
    const float phase = speed * static_cast<float>(t) / core::poses::walk_stride(d);
    const core::Pose p = core::poses::placed(core::poses::walk(d, phase), i == 0 ? 1.5707963f : -1.5707963f,
                                             Eigen::Vector3f(x, 0.0f, i == 0 ? 0.0f : separation));
    core::forward_kinematics(d, p, s);
    return true;
  };
}

}  // namespace mh::fusion::testing
