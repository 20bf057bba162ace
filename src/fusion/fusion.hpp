// Skeleton fusion: merges the skeletons of several member trackers (already in hub space)
// into one skeleton per person, sampled at a common output time.
//
// Per output: every member's bodies are sampled at time t (interpolated between its
// frames, or predicted from its recent frames up to max_prediction - where another member
// has data at t and is much more accurate, by following that member's motion over the
// prediction interval: transfer_motion), associated with the
// fused people (Hungarian assignment on mean joint distance, gated, with a bonus for the
// previous binding so identities do not swap), then fused per joint with weights
// confidence x accuracy(member, joint): positions by weighted mean, rotations by Markley's
// weighted quaternion average; joints nobody sees are filled from the parent with the
// person's learnt offsets, and bone lengths are pulled to each person's running estimate
// (the less certain end of a bone moves). Optionally a simulate stage and a One Euro filter
// are applied to the fused output. See docs/FUSION.md.
//
// Thread-safety: a FusionEngine is used by one thread (the hub thread). After construction
// add_frame() and fuse() do not allocate.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/body_model.hpp"
#include "core/params.hpp"
#include "core/skeleton.hpp"
#include "core/tracker.hpp"
#include "fusion/one_euro.hpp"
#include "fusion/simulate.hpp"

namespace mh::fusion {

using JointWeights = std::array<float, core::kJointCount>;

// Per-joint accuracies (relative inverse variances) of a member: its tracker type's
// declared profile (core::TrackerType::accuracy, beside each tracker's code), then the
// group's overrides. This file holds no type names.
using TypeAccuracy = core::AccuracyProfile;
using AccuracyProfiles = std::map<std::string, core::AccuracyProfile>;  // type id -> declared profile
// The profile `tracker_type` declares in `declared`, or the neutral 1 everywhere.
TypeAccuracy default_accuracy(const std::string& tracker_type, const AccuracyProfiles& declared);

// Weighted average of unit quaternions (Markley, Cheng, Crassidis, Oshman 2007): the
// eigenvector of the largest eigenvalue of sum w q q^T. Sign-invariant. n <= 16.
Eigen::Quaternionf average_quaternions(const Eigen::Quaternionf* q, const float* w, std::size_t n);

struct MemberConfig {
  core::TrackerId id = 0;
  std::string type;          // tracker type id, for default accuracies ("" = unknown)
  TypeAccuracy accuracy{};   // per joint weights (defaults by type, then config overrides)
  bool accuracy_declared = false;  // the type declared a profile (else the neutral 1 was used)
  double time_offset = 0.0;  // s subtracted from the member's receive times (calibration)
};

struct FusionConfig {
  std::vector<MemberConfig> members;
  double rate = 0.0;            // Hz; 0 = fuse whenever member data arrives
  double delay = 0.0;           // s, output time = now - delay (fixed rate)
  double gate = 0.6;            // m, mean joint distance beyond which a body is not that person
  double hysteresis = 0.2;      // m, cost bonus of the previous binding
  double max_prediction = 0.1;  // s, furthest a member is predicted past its latest frame
  double person_timeout = 0.5;  // s without any member body before a fused person is dropped
  bool bone_lengths = true;
  // A member predicted past its newest frame moves with the motion a member that has data
  // at the output time saw over the same interval (see docs/FUSION.md), instead of being
  // extrapolated on its own.
  bool transfer_motion = true;
  std::optional<OneEuroParams> filter;
  std::optional<SimulateConfig> simulate;
};

std::vector<core::ParamSpec> fusion_param_specs();
// From validated params (validate_params with fusion_param_specs()). Throws
// core::ConfigError naming the key (e.g. "accuracy.2.HAND_X").
// Member types (`member_types`) take their default accuracies from `declared`.
FusionConfig parse_fusion_config(const nlohmann::json& params, const AccuracyProfiles& declared = {});
// What each member is weighed by, for status: id, type, whether the type declared its
// profile or the neutral default is used, and the profile after the group's overrides.
nlohmann::json accuracy_status(const FusionConfig& config);
// One warning per member whose type declares no accuracy profile (or that has no type),
// naming the type and the default used. Empty when every member's type declares one.
std::vector<std::string> accuracy_warnings(const FusionConfig& config);

class FusionEngine {
 public:
  static constexpr std::size_t kMaxMembers = 8;
  static constexpr std::size_t kHistory = 16;  // frames kept per member
  static constexpr std::size_t kMaxPersons = core::kMaxSkeletonsPerFrame;

  explicit FusionEngine(FusionConfig config);
  const FusionConfig& config() const { return config_; }

  // A member's frame in hub space (hub skeleton ids). Frames of other trackers are ignored.
  void add_frame(const core::Frame& f);
  // Newest member sample time (member clock corrected), or kNoTime.
  std::int64_t latest_time_ns() const { return latest_ns_; }
  bool has_new_data() const { return new_data_; }
  // Fuses at `t_ns` (clamped to the members' data and prediction limit, never backwards)
  // into `out` (skeleton source_id = fused person id). False if there is nobody to output.
  bool fuse(std::int64_t t_ns, core::Frame& out);

  // Fused person currently bound to a member body (for tests); 0 if none.
  std::uint64_t person_of(core::TrackerId member, std::uint16_t hub_id) const;

 private:
  struct Member {
    MemberConfig cfg;
    std::array<core::Frame, kHistory> history{};
    std::array<std::int64_t, kHistory> time{};  // corrected sample times
    std::size_t head = 0, count = 0;            // ring: newest at (head + count - 1)
  };
  struct Sampled {
    std::uint16_t hub_id = 0;
    std::array<core::JointPose, core::kJointCount> joints{};
    float lead_weight = 1.0f;  // < 1 when predicted
    std::int64_t receive_ns = 0;
    std::int64_t newest_ns = 0;  // corrected time of the member's newest frame of this body
    std::int64_t lead_ns = 0;    // how far past it `joints` were predicted (0: interpolated)
    std::array<Eigen::Vector3f, core::kJointCount> held{};  // positions of that newest frame
  };
  struct Person {
    bool alive = false;
    std::uint64_t id = 0;
    std::int64_t last_ns = 0;
    std::array<Eigen::Vector3f, core::kJointCount> pos{};
    std::array<bool, core::kJointCount> has{};
    Eigen::Vector3f velocity = Eigen::Vector3f::Zero();  // of the hips, m/s, smoothed
    std::array<float, core::kJointCount> bone{};         // running bone length estimates
    std::array<std::uint32_t, core::kJointCount> bone_n{};
    std::array<Eigen::Vector3f, core::kJointCount> local{};  // offset from parent in parent's T-pose frame
    std::array<bool, core::kJointCount> has_local{};
    // Per member: the hub skeleton id bound to this person (-1 = none).
    std::array<int, kMaxMembers> bound{};
    // Contributions this cycle.
    std::array<Sampled*, kMaxMembers> contrib{};
  };

  bool sample(const Member& m, std::uint16_t hub_id, std::int64_t t, Sampled& out) const;
  // Positions of body `hub_id` of `m` at corrected time t by interpolation between the
  // frames around it; false if t is outside the member's history.
  bool positions_at(const Member& m, std::uint16_t hub_id, std::int64_t t,
                    std::array<Eigen::Vector3f, core::kJointCount>& pos, std::array<bool, core::kJointCount>& has) const;
  void transfer_motion(Person& p);
  void associate(std::size_t mi, std::int64_t t);
  void fuse_person(Person& p, std::int64_t t, core::Skeleton& out);
  Person* new_person(const Sampled& s, std::int64_t t);

  FusionConfig config_;
  std::vector<Member> members_;
  std::array<Person, kMaxPersons> persons_{};
  std::array<std::array<Sampled, core::kMaxSkeletonsPerFrame>, kMaxMembers> sampled_{};
  std::array<std::size_t, kMaxMembers> sampled_count_{};
  std::optional<Degrader> degrader_;
  std::optional<SkeletonFilter> filter_;
  std::uint64_t next_person_id_ = 1;
  std::uint64_t sequence_ = 0;
  std::int64_t latest_ns_ = core::kNoTime;
  std::int64_t last_out_ns_ = core::kNoTime;
  std::int64_t first_out_ns_ = core::kNoTime;
  bool new_data_ = false;
  core::BodyDimensions default_dims_;
  std::array<std::array<std::uint8_t, core::kJointCount>, core::kJointCount> hops_{};  // joint tree distances
};

}  // namespace mh::fusion
