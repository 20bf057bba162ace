#include "trackers/azure_kinect/k4abt_convert.hpp"

#include <cctype>

namespace mh::trackers::azure_kinect {

namespace {

using core::Joint;

constexpr std::array<std::string_view, kK4abtJointCount> kNames = {
    "PELVIS",        "SPINE_NAVEL",    "SPINE_CHEST", "NECK",        "CLAVICLE_LEFT",  "SHOULDER_LEFT",
    "ELBOW_LEFT",    "WRIST_LEFT",     "HAND_LEFT",   "HANDTIP_LEFT", "THUMB_LEFT",    "CLAVICLE_RIGHT",
    "SHOULDER_RIGHT", "ELBOW_RIGHT",   "WRIST_RIGHT", "HAND_RIGHT",  "HANDTIP_RIGHT", "THUMB_RIGHT",
    "HIP_LEFT",      "KNEE_LEFT",      "ANKLE_LEFT",  "FOOT_LEFT",   "HIP_RIGHT",      "KNEE_RIGHT",
    "ANKLE_RIGHT",   "FOOT_RIGHT",     "HEAD",        "NOSE",        "EYE_LEFT",       "EAR_LEFT",
    "EYE_RIGHT",     "EAR_RIGHT",
};

// From the "Joint hierarchy" table of Microsoft's "Azure Kinect body tracking joints" page.
constexpr std::array<K4abtJoint, kK4abtJointCount> kParents = {
    K4abtJoint::Pelvis,      K4abtJoint::Pelvis,      K4abtJoint::SpineNavel,  K4abtJoint::SpineChest,
    K4abtJoint::SpineChest,  K4abtJoint::ClavicleLeft, K4abtJoint::ShoulderLeft, K4abtJoint::ElbowLeft,
    K4abtJoint::WristLeft,   K4abtJoint::HandLeft,    K4abtJoint::WristLeft,   K4abtJoint::SpineChest,
    K4abtJoint::ClavicleRight, K4abtJoint::ShoulderRight, K4abtJoint::ElbowRight, K4abtJoint::WristRight,
    K4abtJoint::HandRight,   K4abtJoint::WristRight,  K4abtJoint::Pelvis,      K4abtJoint::HipLeft,
    K4abtJoint::KneeLeft,    K4abtJoint::AnkleLeft,   K4abtJoint::Pelvis,      K4abtJoint::HipRight,
    K4abtJoint::KneeRight,   K4abtJoint::AnkleRight,  K4abtJoint::Neck,        K4abtJoint::Head,
    K4abtJoint::Head,        K4abtJoint::Head,        K4abtJoint::Head,        K4abtJoint::Head,
};

// Seed table rows are printed as (x, y, z, w); Eigen takes (w, x, y, z).
Eigen::Quaternionf xyzw(float x, float y, float z, float w) { return Eigen::Quaternionf(w, x, y, z); }

constexpr float h = 0.5f, r = 0.707107f;

std::array<Eigen::Quaternionf, core::kJointCount> make_seed() {
  return {{
      xyzw(h, -h, h, h),    // HIPS
      xyzw(h, -h, h, h),    // SPINE
      xyzw(h, -h, h, h),    // CHEST
      xyzw(h, -h, h, h),    // NECK
      xyzw(r, 0, 0, r),     // SHOULDER_L
      xyzw(r, 0, 0, r),     // ARM_L
      xyzw(r, 0, 0, r),     // FOREARM_L
      xyzw(1, 0, 0, 0),     // HAND_L
      xyzw(r, 0, 0, -r),    // SHOULDER_R
      xyzw(r, 0, 0, -r),    // ARM_R
      xyzw(r, 0, 0, -r),    // FOREARM_R
      xyzw(0, 0, 0, 1),     // HAND_R
      xyzw(h, -h, h, h),    // UPLEG_L
      xyzw(h, -h, h, h),    // LEG_L
      xyzw(h, -h, h, h),    // FOOT_L
      xyzw(0, -r, 0, r),    // TOE_L
      xyzw(-h, -h, -h, h),  // UPLEG_R
      xyzw(-h, -h, -h, h),  // LEG_R
      xyzw(-h, -h, -h, h),  // FOOT_R
      xyzw(r, 0, -r, 0),    // TOE_R (as printed; wrong, see tpose_offsets)
      xyzw(h, -h, h, h),    // HEAD
  }};
}

std::array<Eigen::Quaternionf, core::kJointCount> make_used() {
  auto t = make_seed();
  // k4abt's FOOT_RIGHT frame in a T-pose facing the camera has X towards the heel (camera +Z),
  // Y up (camera -Y), Z to the person's left (camera +X): the matrix [e_z, -e_y, e_x], a
  // 180 degree turn about (1, 0, 1)/sqrt(2), which is its own inverse. The seed prints the
  // turn about (1, 0, -1)/sqrt(2) instead, which leaves the right toe turned 180 degrees
  // about the vertical in a T-pose (its bone pointing backwards).
  t[core::index(Joint::ToeR)] = xyzw(r, 0, r, 0);
  for (auto& q : t) q.normalize();
  return t;
}

const std::array<Eigen::Quaternionf, core::kJointCount> kSeed = make_seed();
const std::array<Eigen::Quaternionf, core::kJointCount> kUsed = make_used();

// Fixed placements of the k4abt joints the hub does not carry, relative to the parent's
// hub rotation applied to hub T-pose directions (metres): plausible for an adult, used
// only when synthesising k4abt bodies.
struct Extra {
  K4abtJoint joint;
  Joint from;               // hub joint giving position and rotation
  Eigen::Vector3f offset;   // in the T-pose frame of the hub (left +X, up +Y, front +Z)
};

const std::array<Extra, 11> kExtras = {{
    {K4abtJoint::HandLeft, Joint::HandL, {0.07f, 0, 0}},
    {K4abtJoint::HandtipLeft, Joint::HandL, {0.16f, 0, 0}},
    {K4abtJoint::ThumbLeft, Joint::HandL, {0.06f, 0, 0.04f}},
    {K4abtJoint::HandRight, Joint::HandR, {-0.07f, 0, 0}},
    {K4abtJoint::HandtipRight, Joint::HandR, {-0.16f, 0, 0}},
    {K4abtJoint::ThumbRight, Joint::HandR, {-0.06f, 0, 0.04f}},
    {K4abtJoint::Nose, Joint::Head, {0, 0.01f, 0.10f}},
    {K4abtJoint::EyeLeft, Joint::Head, {0.03f, 0.04f, 0.08f}},
    {K4abtJoint::EarLeft, Joint::Head, {0.075f, 0.02f, 0}},
    {K4abtJoint::EyeRight, Joint::Head, {-0.03f, 0.04f, 0.08f}},
    {K4abtJoint::EarRight, Joint::Head, {-0.075f, 0.02f, 0}},
}};

bool iequal(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::toupper(static_cast<unsigned char>(a[i])) != std::toupper(static_cast<unsigned char>(b[i])))
      return false;
  return true;
}

}  // namespace

std::string_view name(K4abtJoint j) { return kNames[index(j)]; }

std::optional<K4abtJoint> k4abt_joint_from_name(std::string_view n) {
  constexpr std::string_view prefix = "K4ABT_JOINT_";
  if (n.size() > prefix.size() && iequal(n.substr(0, prefix.size()), prefix)) n.remove_prefix(prefix.size());
  if (iequal(n, "SPINE_NAVAL")) return K4abtJoint::SpineNavel;  // the SDK's own docs use both
  for (std::size_t i = 0; i < kK4abtJointCount; ++i)
    if (iequal(n, kNames[i])) return static_cast<K4abtJoint>(i);
  return std::nullopt;
}

K4abtJoint parent(K4abtJoint j) { return kParents[index(j)]; }

const std::array<Eigen::Quaternionf, core::kJointCount>& seed_offsets() { return kSeed; }
const std::array<Eigen::Quaternionf, core::kJointCount>& tpose_offsets() { return kUsed; }

Eigen::Quaternionf rotation_to_hub(Joint j, const Eigen::Quaternionf& q_camera,
                                   const std::array<Eigen::Quaternionf, core::kJointCount>& offsets) {
  return (kHubFromCamera * q_camera * offsets[core::index(j)] * kHubFromCamera.conjugate()).normalized();
}

Eigen::Quaternionf rotation_to_hub(Joint j, const Eigen::Quaternionf& q_camera) {
  return rotation_to_hub(j, q_camera, kUsed);
}

Eigen::Quaternionf rotation_from_hub(Joint j, const Eigen::Quaternionf& r_hub) {
  return (kHubFromCamera.conjugate() * r_hub * kHubFromCamera * kUsed[core::index(j)].conjugate()).normalized();
}

core::ValueError check_body(K4abtBody& body, int& joint, float max_abs_position_mm) {
  joint = -1;
  for (std::size_t j = 0; j < kK4abtJointCount; ++j) {
    K4abtJointSample& s = body.joints[j];
    core::ValueError e = core::check_position(s.position_mm, max_abs_position_mm);
    if (e == core::ValueError::None) e = core::check_rotation(s.orientation);
    if (e != core::ValueError::None) {
      joint = static_cast<int>(j);
      return e;
    }
  }
  return core::ValueError::None;
}

void to_hub(const K4abtBody& body, core::Skeleton& out) {
  out.source_id = body.id;
  for (std::size_t i = 0; i < core::kJointCount; ++i) {
    const Joint j = static_cast<Joint>(i);
    const K4abtJointSample& k = body[kK4abtForHub[i]];
    core::JointPose& p = out.joints[i];
    p.position = position_to_hub(k.position_mm);
    p.rotation = rotation_to_hub(j, k.orientation);
    p.confidence = confidence_from_k4abt(k.confidence);
  }
}

void from_hub(const core::Skeleton& s, std::uint64_t id, K4abtBody& out) {
  out.id = id;
  for (std::size_t i = 0; i < core::kJointCount; ++i) {
    const Joint j = static_cast<Joint>(i);
    const core::JointPose& p = s.joints[i];
    K4abtJointSample& k = out[kK4abtForHub[i]];
    k.position_mm = position_from_hub(p.position);
    k.orientation = rotation_from_hub(j, p.rotation);
    k.confidence = static_cast<std::uint8_t>(p.confidence);
  }
  for (const Extra& e : kExtras) {
    const core::JointPose& p = s[e.from];
    K4abtJointSample& k = out[e.joint];
    k.position_mm = position_from_hub(p.position + p.rotation * e.offset);
    k.orientation = out[parent(e.joint)].orientation;
    k.confidence = static_cast<std::uint8_t>(p.confidence);
  }
}

core::AccuracyProfile k4abt_accuracy() {
  // Depth camera: torso well seen, hands and feet noisy and often wrong; rotations of end
  // joints are guesses.
  using core::Joint;
  return core::AccuracyProfile::uniform(1.0f, 0.5f)
      .set_position({Joint::ForearmL, Joint::ForearmR}, 0.6f)
      .set_position({Joint::HandL, Joint::HandR}, 0.25f)
      .set_position({Joint::FootL, Joint::FootR, Joint::ToeL, Joint::ToeR}, 0.4f)
      .set_rotation({Joint::HandL, Joint::HandR}, 0.1f)
      .set_rotation({Joint::FootL, Joint::FootR, Joint::ToeL, Joint::ToeR}, 0.2f);
}

}  // namespace mh::trackers::azure_kinect
