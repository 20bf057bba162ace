#include "fusion/fusion.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "fusion/association.hpp"
#include "fusion/calibration.hpp"

namespace mh::fusion {

using core::Joint;
using core::ParamSpec;
using core::ParamType;

namespace {

constexpr float kLeadScale = 0.05f;          // s: a prediction this far ahead halves a member's weight
constexpr double kHistoryFitWindow = 0.2;    // s of past frames used to predict a member forward
constexpr std::uint32_t kBoneWarmup = 30;    // samples before bone lengths are enforced
constexpr std::uint32_t kBoneMeanSamples = 200;
constexpr int kBonePasses = 4;               // projection sweeps (a joint is child of one bone, parent of others)
constexpr float kIdJump = 0.3f;              // m of hips motion between two frames of one body id
// A predicted member follows another member's motion only where that member's accuracy
// (inverse variance) is at least this many times its own (see transfer_motion).
constexpr float kTransferAccuracyRatio = 4.0f;

JointWeights fill(float v) {
  JointWeights w;
  w.fill(v);
  return w;
}

}  // namespace

TypeAccuracy default_accuracy(const std::string& type, const AccuracyProfiles& declared) {
  if (auto it = declared.find(type); it != declared.end()) return it->second;
  return core::AccuracyProfile::neutral();
}

Eigen::Quaternionf average_quaternions(const Eigen::Quaternionf* q, const float* w, std::size_t n) {
  if (n == 0) return Eigen::Quaternionf::Identity();
  if (n == 1) return q[0].normalized();
  Eigen::Matrix4f M = Eigen::Matrix4f::Zero();
  float W = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector4f v = q[i].normalized().coeffs();
    M += w[i] * v * v.transpose();
    W += w[i];
  }
  if (!(W > 0)) return q[0].normalized();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4f> es(M);
  Eigen::Vector4f v = es.eigenvectors().col(3);  // eigenvalues ascending
  Eigen::Quaternionf r(v[3], v[0], v[1], v[2]);
  if (r.dot(q[0]) < 0) r.coeffs() = -r.coeffs();  // keep the first input's hemisphere
  return r.normalized();
}

std::vector<ParamSpec> fusion_param_specs() {
  return {
      {.key = "members", .type = ParamType::IntList, .description = "Tracker ids fused by this group",
       .min = 0, .max = static_cast<double>(core::kMaxTrackerId), .required = true},
      {.key = "member_types", .type = ParamType::StringMap, .default_value = nlohmann::json::object(),
       .description = "Tracker type per member id ({\"1\" = \"<type id>\"}) whose declared accuracy profile the "
                      "member starts from; defaults to each member's tracker type in the hub"},
      {.key = "accuracy", .type = ParamType::Table, .default_value = nlohmann::json::object(),
       .description = "Position weight per member and joint: {\"<id>\" = { default = 1.0, HAND_L = 4.0 }} "
                      "or {\"<id>\" = 2.0}; overrides the type defaults"},
      {.key = "rotation_accuracy", .type = ParamType::Table, .default_value = nlohmann::json::object(),
       .description = "Rotation weight per member and joint, like accuracy"},
      {.key = "time_offsets", .type = ParamType::Table, .default_value = nlohmann::json::object(),
       .description = "Per member id: seconds its frames arrive later than the motion happened relative to the "
                      "others (motionhub calibrate measures it)",
       .unit = "s"},
      {.key = "rate", .type = ParamType::Double, .default_value = 0.0,
       .description = "Output rate; 0 = fuse whenever member data arrives", .unit = "Hz", .min = 0.0, .max = 1000.0},
      {.key = "delay", .type = ParamType::Double, .default_value = 0.0,
       .description = "With a fixed rate: fuse at now - delay (more interpolation, less prediction)", .unit = "s",
       .min = 0.0, .max = 1.0},
      {.key = "gate", .type = ParamType::Double, .default_value = 0.6,
       .description = "Mean joint distance beyond which a body is not taken for a fused person", .unit = "m",
       .min = 0.01, .max = 10.0},
      {.key = "hysteresis", .type = ParamType::Double, .default_value = 0.2,
       .description = "Cost bonus of a body's previous person, so identities do not swap", .unit = "m",
       .min = 0.0, .max = 5.0},
      {.key = "max_prediction", .type = ParamType::Double, .default_value = 0.1,
       .description = "Furthest a member is predicted past its latest frame", .unit = "s", .min = 0.0, .max = 1.0},
      {.key = "person_timeout", .type = ParamType::Double, .default_value = 0.5,
       .description = "A fused person no member sees for this long is dropped", .unit = "s", .min = 0.01,
       .max = 60.0},
      {.key = "bone_lengths", .type = ParamType::Bool, .default_value = true,
       .description = "Keep bone lengths at each person's running estimate"},
      {.key = "transfer_motion", .type = ParamType::Bool, .default_value = true,
       .description = "Move a member predicted past its newest frame with the motion a member that has data at the "
                      "output time saw over that interval (a late depth camera follows the markers), instead of "
                      "extrapolating it alone"},
      {.key = "filter", .type = ParamType::Table,
       .description = "One Euro filter on the fused output (min_cutoff, beta, d_cutoff, rotation_min_cutoff, "
                      "rotation_beta); absent = off"},
      {.key = "simulate", .type = ParamType::Table,
       .description = "Simulate stage on the fused output (noise, bias, dropout, occlude, joints, position, "
                      "rotation; latency and rate do not apply here); absent = off"},
  };
}

namespace {
void apply_accuracy(const nlohmann::json& table, const std::string& key, core::TrackerId id, JointWeights& w) {
  const std::string sid = std::to_string(id);
  if (!table.contains(sid)) return;
  const auto& v = table.at(sid);
  const std::string where = key + "." + sid;
  auto number = [&](const nlohmann::json& x, const std::string& k) {
    if (!x.is_number() || !(x.get<double>() >= 0.0)) throw core::ConfigError(k, "expected a number >= 0");
    return x.get<float>();
  };
  if (v.is_number()) {
    w = fill(number(v, where));
    return;
  }
  if (!v.is_object()) throw core::ConfigError(where, "expected a number or a table of joint weights");
  if (v.contains("default")) w = fill(number(v.at("default"), where + ".default"));
  for (auto it = v.begin(); it != v.end(); ++it) {
    if (it.key() == "default") continue;
    const auto j = core::joint_from_name(it.key());
    if (!j) throw core::ConfigError(where + "." + it.key(), "unknown joint (expected a name like HAND_L, or default)");
    w[core::index(*j)] = number(it.value(), where + "." + it.key());
  }
}
}  // namespace

FusionConfig parse_fusion_config(const nlohmann::json& p, const AccuracyProfiles& declared) {
  FusionConfig c;
  const auto& members = p.at("members");
  if (members.empty()) throw core::ConfigError("members", "expected at least one member tracker id");
  if (members.size() > FusionEngine::kMaxMembers)
    throw core::ConfigError("members", "at most " + std::to_string(FusionEngine::kMaxMembers) + " members");
  for (const auto& m : members) {
    MemberConfig mc;
    mc.id = static_cast<core::TrackerId>(m.get<int>());
    for (const auto& o : c.members)
      if (o.id == mc.id) throw core::ConfigError("members", "tracker " + std::to_string(mc.id) + " listed twice");
    c.members.push_back(mc);
  }
  auto check_keys = [&](const nlohmann::json& table, const std::string& key) {
    for (auto it = table.begin(); it != table.end(); ++it) {
      const bool known = std::any_of(c.members.begin(), c.members.end(),
                                     [&](const MemberConfig& m) { return std::to_string(m.id) == it.key(); });
      if (!known) throw core::ConfigError(key + "." + it.key(), "not a member id (members: " + members.dump() + ")");
    }
  };
  const auto& types = p.value("member_types", nlohmann::json::object());
  const auto& acc = p.value("accuracy", nlohmann::json::object());
  const auto& racc = p.value("rotation_accuracy", nlohmann::json::object());
  const auto& offsets = p.value("time_offsets", nlohmann::json::object());
  check_keys(types, "member_types");
  check_keys(acc, "accuracy");
  check_keys(racc, "rotation_accuracy");
  check_keys(offsets, "time_offsets");
  for (auto& m : c.members) {
    const std::string sid = std::to_string(m.id);
    if (types.contains(sid)) m.type = types.at(sid).get<std::string>();
    m.accuracy = default_accuracy(m.type, declared);
    m.accuracy_declared = declared.count(m.type) > 0;
    apply_accuracy(acc, "accuracy", m.id, m.accuracy.position);
    apply_accuracy(racc, "rotation_accuracy", m.id, m.accuracy.rotation);
    if (offsets.contains(sid)) {
      const auto& v = offsets.at(sid);
      if (!v.is_number() || std::abs(v.get<double>()) > 10.0)
        throw core::ConfigError("time_offsets." + sid, "expected seconds in [-10, 10]");
      m.time_offset = v.get<double>();
    }
  }
  c.rate = p.value("rate", 0.0);
  c.delay = p.value("delay", 0.0);
  c.gate = p.value("gate", 0.6);
  c.hysteresis = p.value("hysteresis", 0.2);
  c.max_prediction = p.value("max_prediction", 0.1);
  c.person_timeout = p.value("person_timeout", 0.5);
  c.bone_lengths = p.value("bone_lengths", true);
  c.transfer_motion = p.value("transfer_motion", true);
  if (p.contains("filter") && !p.at("filter").is_null()) c.filter = parse_filter(p.at("filter"), "filter");
  if (p.contains("simulate") && !p.at("simulate").is_null()) c.simulate = parse_simulate(p.at("simulate"), "simulate");
  return c;
}

nlohmann::json accuracy_status(const FusionConfig& c) {
  nlohmann::json members = nlohmann::json::array();
  for (const auto& m : c.members)
    members.push_back({{"id", m.id},
                       {"type", m.type},
                       {"accuracy_profile", m.accuracy_declared ? "declared by the type" : "default (weight 1)"},
                       {"accuracy", m.accuracy.to_json()}});
  return members;
}

std::vector<std::string> accuracy_warnings(const FusionConfig& c) {
  std::vector<std::string> out;
  for (const auto& m : c.members) {
    if (m.accuracy_declared) continue;
    const std::string who = "member tracker " + std::to_string(m.id);
    out.push_back((m.type.empty() ? who + " has no known type (not in the hub when the group was created, no "
                                          "member_types entry)"
                                  : who + "'s type '" + m.type + "' declares no accuracy profile") +
                  "; it is weighed with the default accuracy 1 on every joint unless accuracy / "
                  "rotation_accuracy set it");
  }
  return out;
}

FusionEngine::FusionEngine(FusionConfig config) : config_(std::move(config)) {
  if (config_.members.size() > kMaxMembers) throw core::ConfigError("members", "too many members");
  members_.resize(config_.members.size());
  for (std::size_t i = 0; i < members_.size(); ++i) members_[i].cfg = config_.members[i];
  if (config_.simulate) degrader_.emplace(*config_.simulate);
  if (config_.filter) filter_.emplace(*config_.filter);
  default_dims_ = core::BodyDimensions::from_height(1.75f);
  // Hops between joints in the joint tree (through their lowest common ancestor).
  std::array<std::array<std::uint8_t, core::kJointCount>, core::kJointCount> up{};  // up[j][a]: hops j -> ancestor a
  for (auto& r : up) r.fill(0xFF);
  for (std::size_t j = 0; j < core::kJointCount; ++j) {
    std::uint8_t h = 0;
    for (std::size_t a = j;; a = core::kJoints[a].parent, ++h) {
      up[j][a] = h;
      if (core::kJoints[a].parent == core::kNoParent) break;
    }
  }
  for (std::size_t i = 0; i < core::kJointCount; ++i)
    for (std::size_t j = 0; j < core::kJointCount; ++j) {
      int best = 0xFF;
      for (std::size_t a = 0; a < core::kJointCount; ++a)
        if (up[i][a] != 0xFF && up[j][a] != 0xFF) best = std::min(best, up[i][a] + up[j][a]);
      hops_[i][j] = static_cast<std::uint8_t>(best);
    }
}

void FusionEngine::add_frame(const core::Frame& f) {
  for (auto& m : members_) {
    if (m.cfg.id != f.tracker_id) continue;
    const std::size_t slot = (m.head + m.count) % kHistory;
    if (m.count == kHistory) m.head = (m.head + 1) % kHistory;
    else ++m.count;
    m.history[slot] = f;
    m.time[slot] = f.receive_time_ns - core::seconds_to_ns(m.cfg.time_offset);
    if (latest_ns_ == core::kNoTime || m.time[slot] > latest_ns_) latest_ns_ = m.time[slot];
    new_data_ = true;
    return;
  }
}

namespace {
const core::Skeleton* find_body(const core::Frame& f, std::uint16_t id) {
  for (std::uint8_t i = 0; i < f.skeleton_count; ++i)
    if (f.skeletons[i].id == id) return &f.skeletons[i];
  return nullptr;
}
}  // namespace

bool FusionEngine::sample(const Member& m, std::uint16_t id, std::int64_t t, Sampled& out) const {
  // Frames holding this body, newest first (at most kHistory).
  std::array<std::size_t, kHistory> idx{};
  std::array<const core::Skeleton*, kHistory> sk{};
  std::size_t n = 0;
  for (std::size_t k = m.count; k-- > 0;) {
    const std::size_t s = (m.head + k) % kHistory;
    if (const core::Skeleton* b = find_body(m.history[s], id)) {
      // A jump means the tracker gave this id to someone else: the history ends there.
      if (n > 0 && (b->joints[0].position - sk[n - 1]->joints[0].position).norm() > kIdJump) break;
      idx[n] = s;
      sk[n] = b;
      ++n;
    }
  }
  if (n == 0) return false;
  out.hub_id = id;
  out.lead_weight = 1.0f;
  const std::int64_t t_new = m.time[idx[0]];
  out.receive_ns = m.history[idx[0]].receive_time_ns;
  out.newest_ns = t_new;
  out.lead_ns = 0;
  for (std::size_t j = 0; j < core::kJointCount; ++j) out.held[j] = sk[0]->joints[j].position;
  if (t >= t_new) {
    const double lead = (t - t_new) * 1e-9;
    if (lead > config_.max_prediction + config_.person_timeout) return false;  // stale
    const double lc = std::min(lead, config_.max_prediction);
    out.lead_ns = core::seconds_to_ns(lc);
    out.lead_weight = static_cast<float>(1.0 / (1.0 + (lc / kLeadScale) * (lc / kLeadScale)));
    // Least-squares line through the recent frames, evaluated at the (limited) lead: a
    // prediction that does not amplify the newest frame's noise.
    std::size_t used = 1;
    while (used < n && (t_new - m.time[idx[used]]) * 1e-9 <= kHistoryFitWindow) ++used;
    for (std::size_t j = 0; j < core::kJointCount; ++j) {
      const auto& newest = sk[0]->joints[j];
      out.joints[j] = newest;
      if (newest.confidence == core::Confidence::None || used < 2 || lc <= 0.0) continue;
      double st = 0, stt = 0, sw = 0;
      Eigen::Vector3d sp = Eigen::Vector3d::Zero(), stp = Eigen::Vector3d::Zero();
      for (std::size_t k = 0; k < used; ++k) {
        const auto& jp = sk[k]->joints[j];
        if (jp.confidence == core::Confidence::None) continue;
        const double tk = (m.time[idx[k]] - t_new) * 1e-9;
        sw += 1;
        st += tk;
        stt += tk * tk;
        sp += jp.position.cast<double>();
        stp += tk * jp.position.cast<double>();
      }
      const double den = sw * stt - st * st;
      if (sw < 2 || den <= 1e-12) continue;
      const Eigen::Vector3d b = (sw * stp - st * sp) / den;
      const Eigen::Vector3d a = (sp - b * st) / sw;
      out.joints[j].position = (a + b * lc).cast<float>();
      out.held[j] = a.cast<float>();  // the line at the newest frame: its noise averaged down
    }
    return true;
  }
  // Interpolate between the newest frame at or before t and the next one after it.
  std::size_t k = 1;
  while (k < n && m.time[idx[k]] > t) ++k;
  if (k == n) {  // t before everything we hold: the oldest frame
    out.joints = sk[n - 1]->joints;
    return true;
  }
  const std::int64_t t0 = m.time[idx[k]], t1 = m.time[idx[k - 1]];
  const float a = t1 > t0 ? static_cast<float>(static_cast<double>(t - t0) / static_cast<double>(t1 - t0)) : 1.0f;
  for (std::size_t j = 0; j < core::kJointCount; ++j) {
    const auto& j0 = sk[k]->joints[j];
    const auto& j1 = sk[k - 1]->joints[j];
    auto& o = out.joints[j];
    if (j0.confidence == core::Confidence::None) {
      o = j1;
    } else if (j1.confidence == core::Confidence::None) {
      o = j0;
    } else {
      o.position = (1.0f - a) * j0.position + a * j1.position;
      o.rotation = j0.rotation.slerp(a, j1.rotation).normalized();
      o.confidence = std::min(j0.confidence, j1.confidence);
    }
  }
  return true;
}

bool FusionEngine::positions_at(const Member& m, std::uint16_t id, std::int64_t t,
                                std::array<Eigen::Vector3f, core::kJointCount>& pos,
                                std::array<bool, core::kJointCount>& has) const {
  // Newest frame at or before t (b0) and the oldest one after it (b1).
  const core::Skeleton *b0 = nullptr, *b1 = nullptr;
  std::int64_t t0 = 0, t1 = 0;
  for (std::size_t k = m.count; k-- > 0;) {
    const std::size_t s = (m.head + k) % kHistory;
    const core::Skeleton* b = find_body(m.history[s], id);
    if (!b) continue;
    if (m.time[s] > t) {
      b1 = b;
      t1 = m.time[s];
      continue;
    }
    b0 = b;
    t0 = m.time[s];
    break;
  }
  if (!b0 || !b1) {
    if (b0 && t0 == t) b1 = b0, t1 = t0;  // exactly on the newest frame
    else return false;
  }
  const float a = t1 > t0 ? static_cast<float>(static_cast<double>(t - t0) / static_cast<double>(t1 - t0)) : 0.0f;
  for (std::size_t j = 0; j < core::kJointCount; ++j) {
    has[j] = b0->joints[j].confidence != core::Confidence::None && b1->joints[j].confidence != core::Confidence::None;
    pos[j] = (1.0f - a) * b0->joints[j].position + a * b1->joints[j].position;
  }
  return true;
}

void FusionEngine::transfer_motion(Person& p) {
  // A member with data at the output time (interpolated, not predicted): the most accurate one.
  std::size_t fresh = kMaxMembers;
  float best = 0;
  for (std::size_t mi = 0; mi < members_.size(); ++mi) {
    const Sampled* s = p.contrib[mi];
    if (!s || s->lead_ns > 0) continue;
    float acc = 0;
    for (std::size_t j = 0; j < core::kJointCount; ++j)
      if (s->joints[j].confidence != core::Confidence::None) acc += members_[mi].cfg.accuracy.position[j];
    if (acc > best) best = acc, fresh = mi;
  }
  if (fresh == kMaxMembers) return;
  const Member& f = members_[fresh];
  const std::uint16_t fid = p.contrib[fresh]->hub_id;
  std::array<Eigen::Vector3f, core::kJointCount> from, to;
  std::array<bool, core::kJointCount> has_from, has_to;
  for (std::size_t mi = 0; mi < members_.size(); ++mi) {
    Sampled* s = p.contrib[mi];
    if (!s || mi == fresh || s->lead_ns <= 0) continue;
    // What the fresh member saw happen between this member's newest frame and the time it
    // is predicted to. Outside the fresh member's history: keep the extrapolation.
    if (!positions_at(f, fid, s->newest_ns, from, has_from) ||
        !positions_at(f, fid, s->newest_ns + s->lead_ns, to, has_to))
      continue;
    std::array<Eigen::Vector3f, core::kJointCount> delta;
    std::array<bool, core::kJointCount> has_delta{};
    bool any = false;
    for (std::size_t j = 0; j < core::kJointCount; ++j) {
      has_delta[j] = has_from[j] && has_to[j];
      if (has_delta[j]) delta[j] = to[j] - from[j], any = true;
    }
    if (!any) continue;
    // Each joint follows the nearest joint (in the joint tree) the fresh member sees: the
    // torso follows the head, a forearm its hand; ties average. Only a clearly more accurate
    // joint is followed: a difference of two samples has twice their variance, and the
    // extrapolation averages the predicted member's own noise down.
    const auto& acc_f = f.cfg.accuracy.position;
    const auto& acc_m = members_[mi].cfg.accuracy.position;
    for (std::size_t k = 0; k < core::kJointCount; ++k) {
      auto& jp = s->joints[k];
      if (jp.confidence == core::Confidence::None) continue;
      auto usable = [&](std::size_t j) { return has_delta[j] && acc_f[j] >= kTransferAccuracyRatio * acc_m[j]; };
      int near = 0xFF;
      for (std::size_t j = 0; j < core::kJointCount; ++j)
        if (usable(j)) near = std::min<int>(near, hops_[k][j]);
      if (near == 0xFF) continue;
      Eigen::Vector3f d = Eigen::Vector3f::Zero();
      int n = 0;
      for (std::size_t j = 0; j < core::kJointCount; ++j)
        if (usable(j) && hops_[k][j] == near) d += delta[j], ++n;
      jp.position = s->held[k] + d / static_cast<float>(n);
    }
  }
}

FusionEngine::Person* FusionEngine::new_person(const Sampled& s, std::int64_t t) {
  for (auto& p : persons_) {
    if (p.alive) continue;
    p = Person{};
    p.alive = true;
    p.id = next_person_id_++;
    p.last_ns = t;
    p.bound.fill(-1);
    for (std::size_t j = 0; j < core::kJointCount; ++j) {
      p.pos[j] = s.joints[j].position;
      p.has[j] = s.joints[j].confidence != core::Confidence::None;
    }
    return &p;
  }
  return nullptr;
}

void FusionEngine::associate(std::size_t mi, std::int64_t t) {
  const std::size_t rows = sampled_count_[mi];
  std::array<Person*, kMaxPersons> cols{};
  std::size_t ncols = 0;
  for (auto& p : persons_)
    if (p.alive) cols[ncols++] = &p;
  std::array<float, kMaxAssign * kMaxAssign> cost{};
  for (std::size_t r = 0; r < rows; ++r) {
    const Sampled& s = sampled_[mi][r];
    for (std::size_t c = 0; c < ncols; ++c) {
      const Person& p = *cols[c];
      const float dt = std::clamp(static_cast<float>((t - p.last_ns) * 1e-9), 0.0f, 0.5f);
      const Eigen::Vector3f shift = p.velocity * dt;
      float sum = 0;
      int n = 0;
      for (std::size_t j = 0; j < core::kJointCount; ++j) {
        if (!p.has[j] || s.joints[j].confidence == core::Confidence::None) continue;
        sum += (s.joints[j].position - (p.pos[j] + shift)).norm();
        ++n;
      }
      float v = kForbidden;
      if (n >= 3) {
        const float d = sum / static_cast<float>(n);
        if (d <= config_.gate) v = d - (p.bound[mi] == s.hub_id ? static_cast<float>(config_.hysteresis) : 0.0f);
      }
      // A person already claimed by another body of this member this cycle is never shared
      // (the assignment guarantees it within one member).
      cost[r * kMaxAssign + c] = v;
    }
  }
  std::array<int, kMaxAssign> match{};
  solve_assignment(cost.data(), rows, ncols, kMaxAssign, match.data());
  for (std::size_t c = 0; c < ncols; ++c) cols[c]->bound[mi] = -1;
  for (std::size_t r = 0; r < rows; ++r) {
    Sampled& s = sampled_[mi][r];
    Person* p = match[r] >= 0 ? cols[static_cast<std::size_t>(match[r])] : new_person(s, t);
    if (!p) continue;  // more people than slots
    p->bound[mi] = s.hub_id;
    p->contrib[mi] = &s;
  }
}

void FusionEngine::fuse_person(Person& p, std::int64_t t, core::Skeleton& out) {
  std::array<float, core::kJointCount> W{};
  std::array<Eigen::Quaternionf, kMaxMembers> qs;
  std::array<float, kMaxMembers> qw{};
  std::array<bool, core::kJointCount> measured{};
  const Eigen::Vector3f old_hips = p.pos[0];
  const bool had_hips = p.has[0];
  out.source_id = p.id;
  out.posture = core::Posture::Unknown;
  for (std::size_t j = 0; j < core::kJointCount; ++j) {
    Eigen::Vector3f pos = Eigen::Vector3f::Zero();
    float wp = 0;
    std::size_t nq = 0;
    auto conf = core::Confidence::None;
    for (std::size_t mi = 0; mi < members_.size(); ++mi) {
      const Sampled* s = p.contrib[mi];
      if (!s) continue;
      const auto& jp = s->joints[j];
      const float c = confidence_weight(jp.confidence) * s->lead_weight;
      if (c <= 0) continue;
      const float w = c * members_[mi].cfg.accuracy.position[j];
      const float wr = c * members_[mi].cfg.accuracy.rotation[j];
      if (w > 0) {
        pos += w * jp.position;
        wp += w;
      }
      if (wr > 0) {
        qs[nq] = jp.rotation;
        qw[nq] = wr;
        ++nq;
      }
      conf = std::max(conf, jp.confidence);
    }
    auto& o = out.joints[j];
    if (wp > 0) {
      o.position = pos / wp;
      o.rotation = average_quaternions(qs.data(), qw.data(), nq);
      o.confidence = conf;
      W[j] = wp;
      measured[j] = true;
    }
  }
  // Learn each joint's offset from its parent (parent's T-pose frame) and bone lengths
  // from measured joints, then fill what nobody measured.
  for (std::size_t j = 1; j < core::kJointCount; ++j) {
    const std::size_t par = core::kJoints[j].parent;
    if (!measured[j] || !measured[par]) continue;
    if (out.joints[j].confidence < core::Confidence::Medium || out.joints[par].confidence < core::Confidence::Medium) continue;
    const Eigen::Vector3f d = out.joints[j].position - out.joints[par].position;
    const Eigen::Vector3f local = out.joints[par].rotation.conjugate() * d;
    p.local[j] = p.has_local[j] ? (0.95f * p.local[j] + 0.05f * local) : local;
    p.has_local[j] = true;
    const float len = d.norm();
    const std::uint32_t n = p.bone_n[j];
    const float a = n < kBoneMeanSamples ? 1.0f / static_cast<float>(n + 1) : 1.0f / kBoneMeanSamples;
    p.bone[j] += a * (len - p.bone[j]);
    ++p.bone_n[j];
  }
  for (std::size_t j = 0; j < core::kJointCount; ++j) {
    if (measured[j]) continue;
    auto& o = out.joints[j];
    const std::uint8_t par = core::kJoints[j].parent;
    if (par == core::kNoParent || out.joints[par].confidence == core::Confidence::None) {
      o = core::JointPose{};
      continue;
    }
    const Eigen::Vector3f local = p.has_local[j] ? p.local[j] : default_dims_.offset(static_cast<Joint>(j));
    o.position = out.joints[par].position + out.joints[par].rotation * local;
    o.rotation = out.joints[par].rotation;
    o.confidence = core::Confidence::Low;
    W[j] = 1e-3f;
  }
  for (int pass = 0; config_.bone_lengths && pass < kBonePasses; ++pass) {
    for (std::size_t j = 1; j < core::kJointCount; ++j) {
      const std::size_t par = core::kJoints[j].parent;
      if (p.bone_n[j] < kBoneWarmup || out.joints[j].confidence == core::Confidence::None ||
          out.joints[par].confidence == core::Confidence::None)
        continue;
      Eigen::Vector3f& pj = out.joints[j].position;
      Eigen::Vector3f& pp = out.joints[par].position;
      const Eigen::Vector3f d = pj - pp;
      const float len = d.norm();
      if (len < 1e-6f) continue;
      const float err = len - p.bone[j];
      // The less certain end moves (weights are inverse variances).
      const float share_child = W[par] / (W[par] + W[j] + 1e-9f);
      const Eigen::Vector3f dir = d / len;
      pj -= dir * (err * share_child);
      pp += dir * (err * (1.0f - share_child));
    }
  }
  for (std::size_t j = 0; j < core::kJointCount; ++j) {
    p.pos[j] = out.joints[j].position;
    p.has[j] = out.joints[j].confidence != core::Confidence::None;
  }
  const float dt = static_cast<float>((t - p.last_ns) * 1e-9);
  if (had_hips && p.has[0] && dt > 1e-4f && dt < 0.5f)
    p.velocity += 0.3f * ((p.pos[0] - old_hips) / dt - p.velocity);
  p.last_ns = t;
}

bool FusionEngine::fuse(std::int64_t t, core::Frame& out) {
  if (latest_ns_ == core::kNoTime) return false;
  const std::int64_t max_pred = core::seconds_to_ns(config_.max_prediction);
  const std::int64_t timeout = core::seconds_to_ns(config_.person_timeout);
  // Never predict a live member further than max_prediction past its newest frame.
  for (const auto& m : members_) {
    if (m.count == 0) continue;
    const std::int64_t newest = m.time[(m.head + m.count - 1) % kHistory];
    if (newest < latest_ns_ - timeout) continue;  // a member that went quiet does not hold everyone back
    t = std::min(t, newest + max_pred);
  }
  if (last_out_ns_ != core::kNoTime) t = std::max(t, last_out_ns_ + 1);
  if (first_out_ns_ == core::kNoTime) first_out_ns_ = t;

  for (std::size_t mi = 0; mi < members_.size(); ++mi) {
    const Member& m = members_[mi];
    sampled_count_[mi] = 0;
    if (m.count == 0) continue;
    const core::Frame& newest = m.history[(m.head + m.count - 1) % kHistory];
    for (std::uint8_t i = 0; i < newest.skeleton_count && sampled_count_[mi] < core::kMaxSkeletonsPerFrame; ++i)
      if (sample(m, newest.skeletons[i].id, t, sampled_[mi][sampled_count_[mi]])) ++sampled_count_[mi];
  }
  for (auto& p : persons_) p.contrib.fill(nullptr);
  for (std::size_t mi = 0; mi < members_.size(); ++mi) associate(mi, t);

  out.clear_skeletons();
  out.sequence = sequence_++;
  out.source_time_ns = t;
  out.receive_time_ns = 0;
  for (auto& p : persons_) {
    if (!p.alive) continue;
    const bool seen = std::any_of(p.contrib.begin(), p.contrib.end(), [](const Sampled* s) { return s != nullptr; });
    if (!seen) {
      if (t - p.last_ns > timeout) p.alive = false;
      continue;
    }
    core::Skeleton* s = out.add_skeleton();
    if (!s) break;
    if (config_.transfer_motion) transfer_motion(p);
    fuse_person(p, t, *s);
    for (const Sampled* c : p.contrib)
      if (c) out.receive_time_ns = std::max(out.receive_time_ns, c->receive_ns);
  }
  if (degrader_) degrader_->apply(out, (t - first_out_ns_) * 1e-9);
  if (filter_)
    for (std::uint8_t i = 0; i < out.skeleton_count; ++i) filter_->apply(out.skeletons[i], t);
  new_data_ = false;
  last_out_ns_ = t;
  return out.skeleton_count > 0;
}

std::uint64_t FusionEngine::person_of(core::TrackerId member, std::uint16_t hub_id) const {
  for (std::size_t mi = 0; mi < members_.size(); ++mi) {
    if (members_[mi].cfg.id != member) continue;
    for (const auto& p : persons_)
      if (p.alive && p.bound[mi] == hub_id) return p.id;
  }
  return 0;
}

}  // namespace mh::fusion
