#include "trackers/xsens/xsens_protocol.hpp"

#include <cmath>
#include <cstring>

#include "core/math.hpp"
#include "core/sanitize.hpp"
#include "net/byte_reader.hpp"

namespace mh::trackers::xsens {

using core::Joint;

const std::array<std::string_view, kBodySegments> kSegmentNames = {
    "Pelvis",        "L5",           "L3",          "T12",          "T8",           "Neck",
    "Head",          "RightShoulder", "RightUpperArm", "RightForeArm", "RightHand",   "LeftShoulder",
    "LeftUpperArm",  "LeftForeArm",  "LeftHand",    "RightUpperLeg", "RightLowerLeg", "RightFoot",
    "RightToe",      "LeftUpperLeg", "LeftLowerLeg", "LeftFoot",     "LeftToe",
};

// Hub joint order: HIPS SPINE CHEST NECK, SHOULDER_L ARM_L FOREARM_L HAND_L, SHOULDER_R ...,
// UPLEG_L LEG_L FOOT_L TOE_L, UPLEG_R ..., HEAD.
const std::array<Segment, core::kJointCount> kJointSegment = {
    Segment::Pelvis,        Segment::L3,            Segment::T8,           Segment::Neck,
    Segment::LeftShoulder,  Segment::LeftUpperArm,  Segment::LeftForeArm,  Segment::LeftHand,
    Segment::RightShoulder, Segment::RightUpperArm, Segment::RightForeArm, Segment::RightHand,
    Segment::LeftUpperLeg,  Segment::LeftLowerLeg,  Segment::LeftFoot,     Segment::LeftToe,
    Segment::RightUpperLeg, Segment::RightLowerLeg, Segment::RightFoot,    Segment::RightToe,
    Segment::Head,
};

namespace {

bool finite(std::initializer_list<float> v) {
  for (float f : v)
    if (!std::isfinite(f)) return false;
  return true;
}
constexpr DecodeError from(core::ValueError e) { return core::as_error<DecodeError>(e); }
// MVN sends Euler angles in -180..180 (MotionBuilder's convention); a large finite angle
// still makes a unit quaternion, but one that means nothing.
constexpr float kMaxAbsEulerDeg = 360.0f * 16;

// hub = M * mvn, (x, y, z)_hub = (y, z, x)_mvn: a rotation of 120 degrees about (1, 1, 1).
const Eigen::Quaternionf& q_hub_mvn() {
  static const Eigen::Quaternionf q = [] {
    Eigen::Matrix3f m;
    m << 0, 1, 0,
         0, 0, 1,
         1, 0, 0;
    return Eigen::Quaternionf(m).normalized();
  }();
  return q;
}

// Segment whose origin the hub joint's bone points to in the null pose, as (from, to).
struct BonePair {
  Segment from, to;
};
const std::array<BonePair, core::kJointCount> kBone = {{
    {Segment::Pelvis, Segment::L3},           {Segment::L3, Segment::T8},
    {Segment::T8, Segment::Neck},             {Segment::Neck, Segment::Head},
    {Segment::LeftShoulder, Segment::LeftUpperArm}, {Segment::LeftUpperArm, Segment::LeftForeArm},
    {Segment::LeftForeArm, Segment::LeftHand}, {Segment::LeftForeArm, Segment::LeftHand},  // HAND: incoming
    {Segment::RightShoulder, Segment::RightUpperArm}, {Segment::RightUpperArm, Segment::RightForeArm},
    {Segment::RightForeArm, Segment::RightHand}, {Segment::RightForeArm, Segment::RightHand},
    {Segment::LeftUpperLeg, Segment::LeftLowerLeg}, {Segment::LeftLowerLeg, Segment::LeftFoot},
    {Segment::LeftFoot, Segment::LeftToe},     {Segment::LeftFoot, Segment::LeftToe},  // TOE: incoming
    {Segment::RightUpperLeg, Segment::RightLowerLeg}, {Segment::RightLowerLeg, Segment::RightFoot},
    {Segment::RightFoot, Segment::RightToe},   {Segment::RightFoot, Segment::RightToe},
    {Segment::Neck, Segment::Head},            // HEAD: incoming
}};

constexpr std::size_t seg(Segment s) { return static_cast<std::size_t>(s); }

}  // namespace

std::string_view describe(DecodeError e) {
  switch (e) {
    case DecodeError::None: return "ok";
    case DecodeError::TooShort: return "shorter than the 24-byte header";
    case DecodeError::BadMagic: return "not an MXTP datagram";
    case DecodeError::BadType: return "message type is not two digits";
    case DecodeError::PayloadSizeMismatch: return "payload size in the header differs from the datagram";
    case DecodeError::BadItemCount: return "payload size is not items x record size";
    case DecodeError::BadSegmentId: return "segment id out of range";
    case DecodeError::NotFinite: return "NaN or infinite value";
    case DecodeError::OutOfRange: return "position beyond 10 km or Euler angle beyond 5760 degrees";
    case DecodeError::NotUnitQuaternion: return "orientation is not a unit quaternion";
    case DecodeError::Truncated: return "record runs past the payload";
    case DecodeError::TooLarge: return "reassembled sample exceeds the buffer";
    case DecodeError::DuplicateDatagram: return "duplicate datagram index";
    case DecodeError::TooManyDatagrams: return "inconsistent datagram counter";
  }
  return "?";
}

DecodeError parse_header(const std::uint8_t* d, std::size_t size, Header& h) {
  if (size < kHeaderSize) return DecodeError::TooShort;
  if (std::memcmp(d, "MXTP", 4) != 0) return DecodeError::BadMagic;
  if (d[4] < '0' || d[4] > '9' || d[5] < '0' || d[5] > '9') return DecodeError::BadType;
  h.type = static_cast<std::uint8_t>((d[4] - '0') * 10 + (d[5] - '0'));
  net::ByteReader r(d + 6, kHeaderSize - 6);  // the 24 bytes are there: no read below fails
  std::uint8_t counter = 0;
  r.be(h.sample, counter, h.items, h.time_ms, h.character, h.body_segments, h.props, h.fingers);
  r.skip(2);  // reserved
  r.be(h.payload_size);
  h.datagram_index = counter & 0x7f;
  h.last_datagram = (counter & 0x80) != 0;
  // Older MVN versions leave the size 0 (the bytes were reserved); otherwise it must match.
  if (h.payload_size != 0 && h.payload_size != size - kHeaderSize) return DecodeError::PayloadSizeMismatch;
  return DecodeError::None;
}

std::size_t record_size(std::uint8_t type) {
  switch (type) {
    case 1: return 28;
    case 2: return 32;
    case 3: return 16;
    default: return 0;
  }
}

DecodeError decode_pose_quaternion(std::span<const std::uint8_t> payload, std::size_t items, BodyPose& out) {
  if (payload.size() != items * 32) return DecodeError::BadItemCount;
  for (auto& s : out) s.present = false;
  net::ByteReader r(payload);
  for (std::size_t i = 0; i < items; ++i) {
    std::uint32_t id = 0;
    float x = 0, y = 0, z = 0, qw = 0, qx = 0, qy = 0, qz = 0;
    if (!r.be(id, x, y, z, qw, qx, qy, qz)) return DecodeError::Truncated;  // not reached: size checked
    if (id == 0) return DecodeError::BadSegmentId;
    if (const auto e = core::check_position(x, y, z); e != core::ValueError::None) return from(e);
    Eigen::Quaternionf q(qw, qx, qy, qz);
    if (const auto e = core::check_rotation(q); e != core::ValueError::None) return from(e);
    if (id > kBodySegments) continue;  // props and finger segments
    SegmentPose& s = out[id - 1];
    s.position = {x, y, z};
    s.orientation = q;
    s.present = true;
  }
  return DecodeError::None;
}

DecodeError decode_pose_euler(std::span<const std::uint8_t> payload, std::size_t items, float position_scale,
                              BodyPose& out) {
  if (payload.size() != items * 28) return DecodeError::BadItemCount;
  for (auto& s : out) s.present = false;
  constexpr float kDeg = 3.14159265358979f / 180.0f;
  const Eigen::Quaternionf& c = q_hub_mvn();  // the Y-up frame has the hub's axes
  net::ByteReader r(payload);
  for (std::size_t i = 0; i < items; ++i) {
    std::uint32_t id = 0;
    float x = 0, y = 0, z = 0, rx = 0, ry = 0, rz = 0;
    if (!r.be(id, x, y, z, rx, ry, rz)) return DecodeError::Truncated;  // not reached: size checked
    if (id == 0) return DecodeError::BadSegmentId;
    if (!finite({x, y, z, rx, ry, rz})) return DecodeError::NotFinite;
    if (std::fabs(rx) > kMaxAbsEulerDeg || std::fabs(ry) > kMaxAbsEulerDeg || std::fabs(rz) > kMaxAbsEulerDeg)
      return DecodeError::OutOfRange;
    if (const auto e = core::check_position(x * position_scale, y * position_scale, z * position_scale);
        e != core::ValueError::None)
      return from(e);
    if (id > kBodySegments) continue;
    SegmentPose& s = out[id - 1];
    const Eigen::Quaternionf r_yup = Eigen::AngleAxisf(rz * kDeg, Eigen::Vector3f::UnitZ()) *
                                     Eigen::AngleAxisf(ry * kDeg, Eigen::Vector3f::UnitY()) *
                                     Eigen::AngleAxisf(rx * kDeg, Eigen::Vector3f::UnitX());
    s.position = c.conjugate() * (Eigen::Vector3f(x, y, z) * position_scale);
    s.orientation = (c.conjugate() * r_yup * c).normalized();
    s.present = true;
  }
  return DecodeError::None;
}

DecodeError decode_points(std::span<const std::uint8_t> payload, std::size_t items, std::size_t& count) {
  if (payload.size() != items * 16) return DecodeError::BadItemCount;
  net::ByteReader r(payload);
  for (std::size_t i = 0; i < items; ++i) {
    float x = 0, y = 0, z = 0;
    if (!r.skip(4) || !r.be(x, y, z)) return DecodeError::Truncated;  // not reached: size checked
    if (const auto e = core::check_position(x, y, z); e != core::ValueError::None) return from(e);
  }
  count = items;
  return DecodeError::None;
}

DecodeError decode_meta_name(std::span<const std::uint8_t> payload, char* name, std::size_t cap) {
  if (cap == 0) return DecodeError::None;
  name[0] = '\0';
  const char* p = reinterpret_cast<const char*>(payload.data());
  const char* end = p + payload.size();
  while (p < end) {
    const char* nl = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
    const char* line_end = nl ? nl : end;
    std::string_view line(p, static_cast<std::size_t>(line_end - p));
    while (!line.empty() && (line.back() == '\r' || line.back() == '\0')) line.remove_suffix(1);
    if (line.starts_with("name:")) {
      std::string_view v = line.substr(5);
      while (!v.empty() && v.front() == ' ') v.remove_prefix(1);
      core::to_utf8(v, name, cap);  // MVN on a non-English Windows may send a code-page name
    }
    p = nl ? nl + 1 : end;
  }
  return DecodeError::None;
}

DecodeError decode_scale(std::span<const std::uint8_t> payload, NullPose& out) {
  out.present.reset();
  net::ByteReader r(payload);
  std::uint32_t segments = 0;
  if (!r.be(segments)) return DecodeError::Truncated;
  // Each segment needs at least 16 bytes, so a huge count is caught before looping long.
  if (segments > r.remaining() / 16) return DecodeError::Truncated;
  for (std::uint32_t i = 0; i < segments; ++i) {
    std::uint32_t len = 0;
    std::span<const std::uint8_t> nm;
    float x = 0, y = 0, z = 0;
    if (!r.be(len) || !r.bytes(len, nm) || !r.be(x, y, z)) return DecodeError::Truncated;
    const Eigen::Vector3f v(x, y, z);
    if (const auto e = core::check_position(v); e != core::ValueError::None) return from(e);
    std::string_view name(reinterpret_cast<const char*>(nm.data()), nm.size());
    while (!name.empty() && name.back() == '\0') name.remove_suffix(1);
    for (std::size_t s = 0; s < kBodySegments; ++s) {
      if (kSegmentNames[s] == name) {
        out.origin[s] = v;
        out.present.set(s);
        break;
      }
    }
  }
  // Point definitions follow; validated for bounds so a broken packet is reported.
  if (r.remaining() == 0) return DecodeError::None;
  std::uint32_t points = 0;
  if (!r.be(points)) return DecodeError::Truncated;
  if (points > r.remaining() / 24) return DecodeError::Truncated;
  for (std::uint32_t i = 0; i < points; ++i) {
    std::uint32_t len = 0;
    // segment id, point id; name length, name; flags, position
    if (!r.skip(4) || !r.be(len) || !r.skip(len) || !r.skip(4 + 12)) return DecodeError::Truncated;
  }
  return DecodeError::None;
}

DecodeError decode_timecode(std::span<const std::uint8_t> payload, std::int64_t& ms) {
  ms = -1;
  if (payload.size() < 8) return DecodeError::Truncated;
  const auto* c = reinterpret_cast<const char*>(payload.data());
  auto digits = [&](std::size_t at, std::size_t n, int& v) {
    v = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (at + i >= payload.size() || c[at + i] < '0' || c[at + i] > '9') return false;
      v = v * 10 + (c[at + i] - '0');
    }
    return true;
  };
  int hh, mm, ss, mmm = 0;
  if (!digits(0, 2, hh) || c[2] != ':' || !digits(3, 2, mm) || c[5] != ':' || !digits(6, 2, ss))
    return DecodeError::None;  // a time code we do not understand is not a broken packet
  if (payload.size() >= 12 && (c[8] == '.' || c[8] == ':') && !digits(9, 3, mmm)) mmm = 0;
  ms = ((std::int64_t{hh} * 60 + mm) * 60 + ss) * 1000 + mmm;
  return DecodeError::None;
}

Eigen::Vector3f mvn_to_hub(const Eigen::Vector3f& p) { return {p.y(), p.z(), p.x()}; }
Eigen::Vector3f hub_to_mvn(const Eigen::Vector3f& p) { return {p.z(), p.x(), p.y()}; }
Eigen::Quaternionf mvn_to_hub(const Eigen::Quaternionf& q) { return q_hub_mvn() * q * q_hub_mvn().conjugate(); }
Eigen::Quaternionf hub_to_mvn(const Eigen::Quaternionf& q) { return q_hub_mvn().conjugate() * q * q_hub_mvn(); }

Reference reference_from_null_pose(const NullPose& np) {
  Reference ref;
  for (std::size_t j = 0; j < core::kJointCount; ++j) {
    const auto [from, to] = kBone[j];
    if (!np.present.test(seg(from)) || !np.present.test(seg(to))) continue;
    const Eigen::Vector3f d = mvn_to_hub(Eigen::Vector3f(np.origin[seg(to)] - np.origin[seg(from)]));
    if (d.norm() < 1e-4f) continue;  // zero-length bone: keep identity
    // Normalised: for nearly opposite directions Eigen's FromTwoVectors can leave the norm
    // off by ~1e-3 (found by fuzz_xsens with a leg bone pointing up).
    ref.offset[j] =
        Eigen::Quaternionf::FromTwoVectors(core::tpose_direction(static_cast<Joint>(j)), d.normalized()).normalized();
  }
  return ref;
}

void to_skeleton(const BodyPose& pose, const Reference& ref, core::Skeleton& out) {
  for (std::size_t j = 0; j < core::kJointCount; ++j) {
    const SegmentPose& s = pose[seg(kJointSegment[j])];
    core::JointPose& jp = out.joints[j];
    if (!s.present) {
      jp = core::JointPose{};
      continue;
    }
    jp.position = mvn_to_hub(s.position);
    jp.rotation = (mvn_to_hub(s.orientation) * ref.offset[j]).normalized();
    jp.confidence = core::Confidence::High;
  }
}

// --- Reassembler -------------------------------------------------------------------------

Reassembler::Reassembler(std::int64_t timeout_ns) : timeout_ns_(timeout_ns), joined_(kSlotBytes) {
  for (auto& s : slots_) s.buffer.resize(kSlotBytes);
}

void Reassembler::release(Slot& s, bool count) {
  if (count && s.used) ++incomplete_;
  s.used = false;
  s.have.reset();
  s.last_index = -1;
  s.bytes = 0;
}

void Reassembler::expire(std::int64_t now_ns) {
  for (auto& s : slots_)
    if (s.used && now_ns - s.first_ns > timeout_ns_) release(s, true);
}

std::size_t Reassembler::pending() const {
  std::size_t n = 0;
  for (const auto& s : slots_) n += s.used ? 1 : 0;
  return n;
}

DecodeError Reassembler::add(const Header& h, std::span<const std::uint8_t> payload, std::int64_t now_ns,
                             bool& complete, Sample& out) {
  complete = false;
  if (h.datagram_index == 0 && h.last_datagram) {
    out.header = h;
    out.items = h.items;
    out.payload = payload;
    complete = true;
    return DecodeError::None;
  }
  Slot* slot = nullptr;
  for (auto& s : slots_)
    if (s.used && s.type == h.type && s.character == h.character && s.sample == h.sample) slot = &s;
  if (!slot) {
    for (auto& s : slots_)
      if (!s.used) {
        slot = &s;
        break;
      }
    if (!slot) {  // every slot busy: the oldest sample is the least likely to complete
      slot = &slots_[0];
      for (auto& s : slots_)
        if (s.first_ns < slot->first_ns) slot = &s;
      release(*slot, true);
    }
    slot->used = true;
    slot->type = h.type;
    slot->character = h.character;
    slot->sample = h.sample;
    slot->first_ns = now_ns;
  }
  Slot& s = *slot;
  const int idx = h.datagram_index;
  if (s.have.test(static_cast<std::size_t>(idx))) return DecodeError::DuplicateDatagram;
  if (h.last_datagram) {
    for (int i = idx + 1; i < static_cast<int>(kMaxDatagrams); ++i)
      if (s.have.test(static_cast<std::size_t>(i))) {
        release(s, false);
        return DecodeError::TooManyDatagrams;
      }
    s.last_index = idx;
  } else if (s.last_index >= 0 && idx > s.last_index) {
    release(s, false);
    return DecodeError::TooManyDatagrams;
  }
  if (s.bytes + payload.size() > kSlotBytes) {
    release(s, false);
    return DecodeError::TooLarge;
  }
  std::memcpy(s.buffer.data() + s.bytes, payload.data(), payload.size());
  s.fragments[static_cast<std::size_t>(idx)] = {static_cast<std::uint32_t>(s.bytes),
                                                static_cast<std::uint32_t>(payload.size()), h.items};
  s.bytes += payload.size();
  s.have.set(static_cast<std::size_t>(idx));
  if (idx == 0) s.header = h;
  if (s.last_index < 0 || s.have.count() != static_cast<std::size_t>(s.last_index) + 1) return DecodeError::None;

  std::size_t at = 0, items = 0;
  for (int i = 0; i <= s.last_index; ++i) {
    const Fragment& f = s.fragments[static_cast<std::size_t>(i)];
    std::memcpy(joined_.data() + at, s.buffer.data() + f.offset, f.size);
    at += f.size;
    items += f.items;
  }
  out.header = s.header;
  out.header.last_datagram = true;
  out.items = items;
  out.payload = std::span<const std::uint8_t>(joined_.data(), at);
  complete = true;
  release(s, false);
  return DecodeError::None;
}

}  // namespace mh::trackers::xsens

namespace mh::trackers::xsens {

int fuzz_one_input(const std::uint8_t* data, std::size_t size) noexcept {
  static Reassembler reassembler(1'000'000);
  static std::int64_t clock = 0;
  clock += 100'000;  // 10 datagrams per timeout: exercises expiry too
  reassembler.expire(clock);
  Header h;
  if (parse_header(data, size, h) != DecodeError::None) return 0;
  const std::span<const std::uint8_t> payload(data + kHeaderSize, size - kHeaderSize);
  if (const std::size_t rec = record_size(h.type); rec && payload.size() != std::size_t{h.items} * rec) return 0;
  bool complete = false;
  Reassembler::Sample s;
  if (reassembler.add(h, payload, clock, complete, s) != DecodeError::None || !complete) return 0;
  BodyPose pose;
  NullPose np;
  static Reference reference;  // from the last scale info, as the tracker keeps it
  std::size_t n = 0;
  std::int64_t ms = 0;
  char name[64];
  core::Skeleton sk;
  // Whatever a decoder accepts is finite, within the position bound and unit; so is the
  // hub skeleton made from it.
  auto check_pose = [&] {
    for (const auto& seg : pose)
      if (seg.present && (core::check_position(seg.position) != core::ValueError::None || !core::is_unit(seg.orientation)))
        __builtin_trap();
    to_skeleton(pose, reference, sk);
    for (const auto& j : sk.joints)
      if (core::check_position(j.position) != core::ValueError::None || !core::is_unit(j.rotation, 1e-4))
        __builtin_trap();
  };
  switch (h.type) {
    case 1:
      if (decode_pose_euler(s.payload, s.items, 1.0f, pose) == DecodeError::None) check_pose();
      break;
    case 2:
      if (decode_pose_quaternion(s.payload, s.items, pose) == DecodeError::None) check_pose();
      break;
    case 3: decode_points(s.payload, s.items, n); break;
    case 12:
      decode_meta_name(s.payload, name, sizeof(name));
      if (!core::is_valid_utf8(name)) __builtin_trap();
      break;
    case 13:
      if (decode_scale(s.payload, np) == DecodeError::None) {
        for (std::size_t i = 0; i < kBodySegments; ++i)
          if (np.present.test(i) && core::check_position(np.origin[i]) != core::ValueError::None) __builtin_trap();
        reference = reference_from_null_pose(np);
        for (const auto& q : reference.offset)
          if (!core::is_unit(q, 1e-4)) __builtin_trap();
      }
      break;
    case 25: decode_timecode(s.payload, ms); break;
    default: break;
  }
  return 0;
}

}  // namespace mh::trackers::xsens
