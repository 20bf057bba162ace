#include "trackers/synthetic/synthetic_tracker.hpp"

#include <algorithm>
#include <cmath>

#include "core/registry.hpp"
#include "core/time.hpp"
#include "trackers/synthetic/synthetic_random.hpp"

namespace mh::trackers::synthetic {

using core::ParamSpec;
using core::ParamType;

namespace {
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
// Further behind than this (suspended process, overloaded machine), frames are skipped
// to catch up instead of being published as a stale burst.
constexpr std::int64_t kMaxLagNs = 250'000'000;

std::vector<std::string> motion_choices() { return {kMotionNames.begin(), kMotionNames.end()}; }

Eigen::Vector3d vec3(const core::Params& p, const std::string& key) {
  const auto& j = p.json().at(key);
  return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()};
}
}  // namespace

std::vector<ParamSpec> param_specs() {
  const auto zero3 = nlohmann::json::array({0.0, 0.0, 0.0});
  return {
      {.key = "people", .type = ParamType::Int, .default_value = 2, .description = "Number of people",
       .min = 1, .max = static_cast<double>(core::kMaxSkeletonsPerFrame)},
      {.key = "rate", .type = ParamType::Double, .default_value = 60.0, .description = "Frame rate",
       .unit = "Hz", .min = 1.0, .max = 1000.0},
      {.key = "seed", .type = ParamType::Int, .default_value = 1,
       .description = "Random seed: the same seed gives identical frames", .min = 0, .max = 9007199254740992.0},
      {.key = "motion", .type = ParamType::String, .default_value = "mixed",
       .description = "\"mixed\": each person loops walk, turn, raise arms, sit, crouch, stand; or one fixed "
                      "activity",
       .choices = motion_choices()},
      {.key = "area", .type = ParamType::Double, .default_value = 2.0,
       .description = "Radius of the walking area around the origin", .unit = "m", .min = 0.1, .max = 100.0},
      {.key = "height", .type = ParamType::Double, .default_value = 1.75,
       .description = "Mean body height (each person varies by up to 5%)", .unit = "m", .min = 0.5, .max = 2.5},
      {.key = "noise_position", .type = ParamType::Double, .default_value = 0.0,
       .description = "Gaussian joint position noise, sigma per axis", .unit = "m", .min = 0.0, .max = 1.0},
      {.key = "noise_rotation", .type = ParamType::Double, .default_value = 0.0,
       .description = "Gaussian joint rotation noise, sigma per axis", .unit = "deg", .min = 0.0, .max = 90.0},
      {.key = "dropout", .type = ParamType::Double, .default_value = 0.0,
       .description = "Probability per person per frame that the skeleton is missing", .min = 0.0, .max = 1.0},
      {.key = "latency", .type = ParamType::Double, .default_value = 0.0,
       .description = "Delay from sampling a frame to publishing it", .unit = "s", .min = 0.0, .max = 10.0},
      {.key = "clock_offset", .type = ParamType::Double, .default_value = 0.0,
       .description = "Offset of the simulated source clock from the hub's steady clock", .unit = "s",
       .min = -1e6, .max = 1e6},
      {.key = "frame_position", .type = ParamType::Vec3, .default_value = zero3,
       .description = "Position of the synthetic system's frame in the world (use as the tracker's "
                      "transform position to recover world coordinates)",
       .unit = "m"},
      {.key = "frame_rotation", .type = ParamType::Vec3, .default_value = zero3,
       .description = "Rotation of the synthetic system's frame in the world, Euler XYZ", .unit = "deg"},
      {.key = "id_base", .type = ParamType::Int, .default_value = 0,
       .description = "Source body id of person 0 (large values test id mapping)", .min = 0, .max = 1e18},
      {.key = "respawn", .type = ParamType::Double, .default_value = 0.0,
       .description = "Every this many seconds each person leaves briefly and returns with a new id "
                      "(0 = never)",
       .unit = "s", .min = 0.0, .max = 1e6},
  };
}

Config parse_config(const core::Params& p) {
  Config c;
  c.scene.people = p.get<int>("people");
  c.scene.seed = static_cast<std::uint64_t>(p.get<std::int64_t>("seed"));
  const auto motion = motion_from_name(p.get<std::string>("motion"));
  if (!motion) throw core::ConfigError("motion", "unknown motion '" + p.get<std::string>("motion") + "'");
  c.scene.motion = *motion;
  c.scene.area = p.get<double>("area");
  c.scene.height = p.get<double>("height");
  c.scene.respawn = p.get<double>("respawn");
  c.scene.id_base = static_cast<std::uint64_t>(p.get<std::int64_t>("id_base"));
  c.rate = p.get<double>("rate");
  c.noise_position = p.get<double>("noise_position");
  c.noise_rotation_deg = p.get<double>("noise_rotation");
  c.dropout = p.get<double>("dropout");
  c.latency = p.get<double>("latency");
  c.clock_offset = p.get<double>("clock_offset");
  c.frame.position = vec3(p, "frame_position");
  c.frame.rotation_deg = vec3(p, "frame_rotation");
  if (c.scene.people < 1 || c.scene.people > static_cast<int>(core::kMaxSkeletonsPerFrame))
    throw core::ConfigError("people", "expected 1 to " + std::to_string(core::kMaxSkeletonsPerFrame));
  if (!(c.rate >= 1.0 && c.rate <= 1000.0)) throw core::ConfigError("rate", "expected 1 to 1000 Hz");
  return c;
}

FrameGenerator::FrameGenerator(const Config& config)
    : config_(config),
      scene_(config.scene),
      R_sys_world_(core::quat_from_euler_xyz_deg(config.frame.rotation_deg).conjugate().cast<float>()),
      frame_origin_(config.frame.position.cast<float>()) {}

void FrameGenerator::fill(std::uint64_t k, core::Frame& frame) const {
  const double t = sample_time(k);
  frame.sequence = k;
  frame.clear_skeletons();
  const float sigma_p = static_cast<float>(config_.noise_position);
  const double sigma_r = config_.noise_rotation_deg * kDegToRad;
  for (int i = 0; i < scene_.people(); ++i) {
    // One stream per (seed, frame, person): frame k is the same whether or not others
    // were computed or skipped.
    auto rng = SplitMix64::keyed(config_.scene.seed, k, static_cast<std::uint64_t>(i) + 1);
    const bool dropped = config_.dropout > 0.0 && rng.uniform() < config_.dropout;
    if (dropped || !scene_.present(t, i)) continue;
    core::Skeleton* s = frame.add_skeleton();
    if (!s) break;
    scene_.sample(t, i, *s);
    s->posture = core::Posture::Unknown;  // the hub classifies
    for (auto& j : s->joints) {
      // World -> the synthetic system's frame: p_sys = R^-1 (p_world - origin).
      j.position = R_sys_world_ * (j.position - frame_origin_);
      j.rotation = R_sys_world_ * j.rotation;
      if (sigma_p > 0.0f) {
        j.position += sigma_p * Eigen::Vector3f(static_cast<float>(rng.normal()), static_cast<float>(rng.normal()),
                                                static_cast<float>(rng.normal()));
      }
      if (sigma_r > 0.0) {
        const Eigen::Vector3d v = sigma_r * Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal());
        const double angle = v.norm();
        if (angle > 0.0) {
          const Eigen::Quaternionf q(Eigen::AngleAxisd(angle, v / angle).cast<float>());
          j.rotation = (q * j.rotation).normalized();
        }
      }
    }
  }
}

void SyntheticTracker::run(core::TrackerContext& ctx) {
  const auto start = core::Clock::now();
  const std::int64_t start_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(start.time_since_epoch()).count();
  const std::int64_t latency_ns = core::seconds_to_ns(generator_.config().latency);
  const std::int64_t clock_offset_ns = core::seconds_to_ns(generator_.config().clock_offset);
  const double rate = generator_.config().rate;
  std::uint64_t k = 0;
  for (;;) {
    const std::int64_t sample_ns = generator_.sample_offset_ns(k);
    // Absolute deadlines from the start: no drift, however long each frame took.
    if (!ctx.sleep_until(start + std::chrono::nanoseconds(sample_ns + latency_ns))) break;
    if (core::Frame* f = ctx.begin_frame()) {
      generator_.fill(k, *f);
      f->source_time_ns = start_ns + sample_ns + clock_offset_ns;
      ctx.publish();
      frames_.fetch_add(1, std::memory_order_relaxed);
    }
    ++k;
    const std::int64_t behind = core::now_ns() - (start_ns + generator_.sample_offset_ns(k) + latency_ns);
    if (behind > kMaxLagNs) {
      const auto skip = static_cast<std::uint64_t>(static_cast<double>(behind) * 1e-9 * rate);
      k += skip;
      skipped_.fetch_add(skip, std::memory_order_relaxed);
      ctx.stats().gaps.fetch_add(skip, std::memory_order_relaxed);
    }
  }
}

nlohmann::json SyntheticTracker::info() const {
  const auto& c = generator_.config();
  return {{"people", c.scene.people},
          {"rate", c.rate},
          {"motion", std::string(name(c.scene.motion))},
          {"seed", c.scene.seed},
          {"frames", frames_.load(std::memory_order_relaxed)},
          {"skipped", skipped_.load(std::memory_order_relaxed)}};
}

}  // namespace mh::trackers::synthetic

void mh_register_tracker_synthetic(mh::core::Registry& r) {
  using namespace mh::trackers::synthetic;
  r.trackers.add(mh::core::TrackerType{
      .id = "synthetic",
      .name = "Synthetic people",
      .description = "Procedural people (walk, turn, raise arms, sit, crouch, lie, jump), deterministic from a "
                     "seed, with optional noise, dropout, latency, id changes and their own coordinate frame",
      .params = param_specs(),
      .create = [](const mh::core::Params& p, const mh::core::FactoryEnv&) -> std::unique_ptr<mh::core::Tracker> {
        return std::make_unique<SyntheticTracker>(parse_config(p));
      },
      // Exact generated poses plus the noise it is told to add: the neutral weight, so
      // synthetic members of a test group weigh alike unless the group says otherwise.
      .accuracy = mh::core::AccuracyProfile::neutral(),
  });
}
