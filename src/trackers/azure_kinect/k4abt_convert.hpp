// Azure Kinect body tracking (k4abt) skeletons to the hub's 21-joint skeleton and back:
// joint mapping, millimetres to metres, camera axes to hub axes, confidence, T-pose offsets.
//
// Frames.
//   Camera frame (k4abt's "depth camera 3D coordinate system"): X right, Y down, Z forward
//   (away from the lens), as seen from the camera; millimetres. Every k4abt joint
//   orientation is absolute in that frame: its rotation matrix has the joint's own X, Y, Z
//   axes as columns.
//   Hub frame of this tracker (before the tracker's configured transform): the camera frame
//   turned 180 degrees about X, p_hub = (x, -y, -z) / 1000: X right, Y up, Z towards the
//   camera; origin at the lens.
//
// Facing. A person facing the camera faces -Z in the camera frame (towards the lens) and
// has their left hand towards camera +X (the camera's right). In the hub frame that person
// faces +Z with the left hand towards +X: exactly the hub's canonical T-pose orientation, so
// a T-pose facing the camera yields identity on every joint, and a person with their back to
// the camera has a 180 degree yaw on every joint.
//
// Rotations. k4abt's per-joint frames are not T-pose aligned (e.g. the spine's X axis runs
// up the spine, the left arm's X axis runs out along the arm; see README.md for the whole
// table). With q_hc = the 180 degree turn about X (camera to hub) and offset[j] = the inverse
// of joint j's k4abt orientation in a T-pose facing the camera:
//   rotation_hub(j) = q_hc * q_camera(j) * offset[j] * conj(q_hc)
// offset[] is the seed's "Azure Kinect Offset Values" table except TOE_R, whose printed
// value is wrong by a 180 degree turn (README.md, test SeedTableToeRIsOffBy180DegreesYaw).
//
// Everything here is pure, allocation-free and thread-safe.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include "core/sanitize.hpp"
#include "core/skeleton.hpp"
#include "core/tracker.hpp"

namespace mh::trackers::azure_kinect {

// k4abt_joint_id_t (Body Tracking SDK 1.x), in SDK order; never reorder.
enum class K4abtJoint : std::uint8_t {
  Pelvis, SpineNavel, SpineChest, Neck,
  ClavicleLeft, ShoulderLeft, ElbowLeft, WristLeft, HandLeft, HandtipLeft, ThumbLeft,
  ClavicleRight, ShoulderRight, ElbowRight, WristRight, HandRight, HandtipRight, ThumbRight,
  HipLeft, KneeLeft, AnkleLeft, FootLeft,
  HipRight, KneeRight, AnkleRight, FootRight,
  Head, Nose, EyeLeft, EarLeft, EyeRight, EarRight,
};
inline constexpr std::size_t kK4abtJointCount = 32;
constexpr std::size_t index(K4abtJoint j) { return static_cast<std::size_t>(j); }

// SDK names without the K4ABT_JOINT_ prefix ("SPINE_NAVEL"), as the offline processor's
// "joint_names" list them (some SDK versions spell it "SPINE_NAVAL"; see name matching).
std::string_view name(K4abtJoint j);
// Accepts the SDK spellings case-insensitively, with or without the K4ABT_JOINT_ prefix.
std::optional<K4abtJoint> k4abt_joint_from_name(std::string_view n);
// Parent in the k4abt hierarchy (Pelvis: itself).
K4abtJoint parent(K4abtJoint j);

// The k4abt joint that feeds each hub joint (position and orientation), by hub index.
inline constexpr std::array<K4abtJoint, core::kJointCount> kK4abtForHub = {{
    K4abtJoint::Pelvis,        // HIPS
    K4abtJoint::SpineNavel,    // SPINE
    K4abtJoint::SpineChest,    // CHEST
    K4abtJoint::Neck,          // NECK
    K4abtJoint::ClavicleLeft,  // SHOULDER_L
    K4abtJoint::ShoulderLeft,  // ARM_L
    K4abtJoint::ElbowLeft,     // FOREARM_L
    K4abtJoint::WristLeft,     // HAND_L
    K4abtJoint::ClavicleRight, // SHOULDER_R
    K4abtJoint::ShoulderRight, // ARM_R
    K4abtJoint::ElbowRight,    // FOREARM_R
    K4abtJoint::WristRight,    // HAND_R
    K4abtJoint::HipLeft,       // UPLEG_L
    K4abtJoint::KneeLeft,      // LEG_L
    K4abtJoint::AnkleLeft,     // FOOT_L
    K4abtJoint::FootLeft,      // TOE_L
    K4abtJoint::HipRight,      // UPLEG_R
    K4abtJoint::KneeRight,     // LEG_R
    K4abtJoint::AnkleRight,    // FOOT_R
    K4abtJoint::FootRight,     // TOE_R
    K4abtJoint::Head,          // HEAD
}};

// One k4abt joint as the SDK reports it: camera frame, millimetres, unit quaternion,
// k4abt_joint_confidence_level_t (0 NONE, 1 LOW, 2 MEDIUM, 3 HIGH).
struct K4abtJointSample {
  Eigen::Vector3f position_mm = Eigen::Vector3f::Zero();
  Eigen::Quaternionf orientation = Eigen::Quaternionf::Identity();
  std::uint8_t confidence = 2;
};

// One body of a k4abt frame. `id` is k4abt's body id: it grows for every new person the
// tracker sees and is never reused, so it is passed on as Skeleton::source_id untouched
// (the hub maps it to a small wire id).
struct K4abtBody {
  std::uint64_t id = 0;
  std::array<K4abtJointSample, kK4abtJointCount> joints{};

  K4abtJointSample& operator[](K4abtJoint j) { return joints[index(j)]; }
  const K4abtJointSample& operator[](K4abtJoint j) const { return joints[index(j)]; }
};

// Camera to hub axes: 180 degrees about X.
inline const Eigen::Quaternionf kHubFromCamera{0.0f, 1.0f, 0.0f, 0.0f};  // (w, x, y, z)

inline Eigen::Vector3f position_to_hub(const Eigen::Vector3f& mm) {
  return {mm.x() * 0.001f, -mm.y() * 0.001f, -mm.z() * 0.001f};
}
inline Eigen::Vector3f position_from_hub(const Eigen::Vector3f& m) {
  return {m.x() * 1000.0f, -m.y() * 1000.0f, -m.z() * 1000.0f};
}

// The seed's "Azure Kinect Offset Values" table exactly as printed, by hub joint.
const std::array<Eigen::Quaternionf, core::kJointCount>& seed_offsets();
// The offsets this tracker uses: the seed's table with TOE_R corrected.
const std::array<Eigen::Quaternionf, core::kJointCount>& tpose_offsets();

// rotation_hub = q_hc * q_camera * offsets[j] * conj(q_hc), normalised; `offsets` defaults
// to tpose_offsets().
Eigen::Quaternionf rotation_to_hub(core::Joint j, const Eigen::Quaternionf& q_camera);
Eigen::Quaternionf rotation_to_hub(core::Joint j, const Eigen::Quaternionf& q_camera,
                                   const std::array<Eigen::Quaternionf, core::kJointCount>& offsets);
// The inverse: the k4abt orientation (camera frame) of hub joint j with hub rotation r.
Eigen::Quaternionf rotation_from_hub(core::Joint j, const Eigen::Quaternionf& r_hub);

// k4abt confidence levels map 1:1 (values outside 0..3 are treated as NONE).
constexpr core::Confidence confidence_from_k4abt(int level) {
  return level >= 0 && level <= 3 ? static_cast<core::Confidence>(level) : core::Confidence::None;
}

// The check every k4abt body passes before conversion (live SDK or JSON file), with the
// shared limits of core/sanitize.hpp: positions finite and within `max_abs_position_mm`
// (default 10 km, the core bound), orientations unit quaternions (|norm - 1| <= 0.01,
// near-unit ones normalised in place). Returns the first problem and its joint index
// (k4abt order), None and -1 when the body is fine. What passes converts to a valid hub
// skeleton (finite, in range, unit rotations).
core::ValueError check_body(K4abtBody& body, int& joint, float max_abs_position_mm = core::kMaxAbsPositionM * 1000.0f);

// Fills out.source_id and the 21 joints (positions in metres in the hub frame, T-pose
// relative rotations, confidence). Leaves id and posture alone.
void to_hub(const K4abtBody& body, core::Skeleton& out);

// The inverse, for emulators and test data: a k4abt body whose conversion gives back `s`.
// The 11 k4abt joints the hub does not carry (hand, hand tip, thumb, nose, eyes, ears) are
// placed from their parents with fixed offsets and take their parent's orientation.
void from_hub(const core::Skeleton& s, std::uint64_t id, K4abtBody& out);

// How well k4abt body tracking measures each joint (the fusion weights of both k4abt
// tracker types, azure-kinect and azure-kinect-json): a depth camera sees the torso well,
// hands and feet noisily and often wrongly; rotations of end joints are guesses.
core::AccuracyProfile k4abt_accuracy();

}  // namespace mh::trackers::azure_kinect
