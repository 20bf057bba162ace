#include "trackers/xsens/xsens_tracker.hpp"

#include <fmt/format.h>

#include <cstring>

#include "core/decode_guard.hpp"
#include "core/registry.hpp"
#include "core/time.hpp"

namespace mh::trackers::xsens {

using core::ParamSpec;
using core::ParamType;

namespace {
// Larger than any datagram MVN sends (it splits at the MTU), so an oversized one is seen
// as such; also bounds what one datagram can put into the reassembler.
constexpr std::size_t kRecvBufferSize = 16 * 1024;
constexpr std::size_t kRecvBatch = 8;  // datagrams per recvmmsg: a few characters' samples
// With pose_type auto, Euler poses are ignored for this long after a quaternion pose.
constexpr std::int64_t kPreferQuaternionNs = 1'000'000'000;
// A character that sent anything within this time is expected in every sample's frame.
constexpr std::int64_t kActiveCharacterNs = 1'000'000'000;
// An open frame still missing active characters waits this long for more datagrams
// (MVN sends a sample's characters back to back) before it is published anyway.
constexpr auto kGroupWait = std::chrono::milliseconds(2);

bool handled_type(std::uint8_t t) { return t == 1 || t == 2 || t == 3 || t == 12 || t == 13 || t == 25; }
}  // namespace

std::vector<ParamSpec> param_specs() {
  return {
      {.key = "host", .type = ParamType::String, .default_value = "0.0.0.0",
       .description = "Local address to bind (0.0.0.0 = every interface)"},
      {.key = "port", .type = ParamType::Int, .default_value = kDefaultPort,
       .description = "UDP port MVN streams to (MVN's default 9763; 0 = any free port)", .min = 0, .max = 65535},
      {.key = "multicast_group", .type = ParamType::String, .default_value = "",
       .description = "Multicast group to join if MVN streams to one (224.0.0.0/4), empty for none"},
      {.key = "pose_type", .type = ParamType::String, .default_value = "auto",
       .description = "Pose messages to use: \"quaternion\" (type 02), \"euler\" (type 01), or \"auto\" "
                      "(quaternion when MVN sends it, else Euler)",
       .choices = {"auto", "quaternion", "euler"}},
      {.key = "euler_units", .type = ParamType::String, .default_value = "m",
       .description = "Position unit of Euler pose messages (type 01)", .choices = {"m", "cm"}},
      {.key = "reassembly_timeout", .type = ParamType::Double, .default_value = 0.1,
       .description = "Discard a sample split over several datagrams if it is still incomplete after this long",
       .unit = "s", .min = 0.001, .max = 10.0},
  };
}

Config parse_config(const core::Params& params) {
  Config c;
  c.bind.address = params.get<std::string>("host");
  c.bind.port = static_cast<std::uint16_t>(params.get<int>("port"));
  c.bind.multicast_group = params.get<std::string>("multicast_group");
  c.bind.receive_buffer_bytes = 1 << 20;  // a few 23-segment samples of several characters
  const auto pt = params.get<std::string>("pose_type");
  if (pt == "auto") c.pose_type = PoseType::Auto;
  else if (pt == "quaternion") c.pose_type = PoseType::Quaternion;
  else if (pt == "euler") c.pose_type = PoseType::Euler;
  else throw core::ConfigError("pose_type", "expected \"auto\", \"quaternion\" or \"euler\"");
  const auto units = params.get<std::string>("euler_units");
  if (units != "m" && units != "cm") throw core::ConfigError("euler_units", "expected \"m\" or \"cm\"");
  c.euler_position_scale = units == "cm" ? 0.01f : 1.0f;
  c.reassembly_timeout_ns = core::seconds_to_ns(params.get<double>("reassembly_timeout"));
  return c;
}

XsensTracker::XsensTracker(Config config)
    : config_(std::move(config)),
      batch_(kRecvBufferSize, kRecvBatch),
      reassembler_(config_.reassembly_timeout_ns),
      // Past the timeout (expire() drops samples strictly older), rounded up to the ms.
      expiry_wait_((config_.reassembly_timeout_ns + 1'999'999) / 1'000'000) {
  // Errors name host, port, multicast_group or multicast_interface; a port in use is retried.
  socket_ = net::bind_tracker_socket(config_.bind);
  local_ = socket_.local_endpoint();
}

void XsensTracker::run(core::TrackerContext& ctx) {
  if (runs_++ > 0) net::discard_queued(socket_);  // datagrams queued while stopped are stale
  open_ = false;
  frame_ = nullptr;
  struct Handler {
    XsensTracker& self;
    core::TrackerContext& ctx;
    // Asked after every batch and every timeout: the place where incomplete samples expire.
    std::chrono::milliseconds wait() {
      self.reassembler_.expire(core::now_ns());
      self.incomplete_.store(self.reassembler_.incomplete(), std::memory_order_relaxed);
      if (self.open_) return kGroupWait;
      // Every incomplete sample still held is younger than the timeout, so all are expired
      // by the time it has passed again (a sample that started before this call waits at
      // most twice the timeout when nothing else arrives; while MVN streams, wait() runs
      // after every batch and expiry is prompt).
      if (self.reassembler_.pending() > 0) return self.expiry_wait_;
      return net::kWaitForever;  // nothing to close or expire: no wake-up until a datagram
    }
    void on_idle() {
      if (self.open_) self.flush(ctx);
    }
    void on_datagram(const net::Datagram& d) {
      // Whatever the decode path throws costs that datagram (malformed), never the tracker.
      try {
        self.handle_datagram(ctx, d.data, d.size, d.arrival_ns);
      } catch (const std::exception& e) {
        core::report_decode_exception(ctx, d.size, d.from.ip, d.from.port, e);
      }
    }
  } handler{*this, ctx};
  net::receive_loop(ctx, socket_, batch_, handler);
  if (open_) flush(ctx);
}

void XsensTracker::malformed(core::TrackerContext& ctx, DecodeError e, std::uint8_t type, std::size_t size) {
  char why[160];
  const auto res = fmt::format_to_n(why, sizeof(why) - 1, "MXTP{:02}: {}, {} bytes", type, describe(e), size);
  *res.out = '\0';
  ctx.report_malformed(why);
}

void XsensTracker::handle_datagram(core::TrackerContext& ctx, const std::uint8_t* data, std::size_t size,
                                   std::int64_t arrival_ns) {
  Header h;
  if (const auto e = parse_header(data, size, h); e != DecodeError::None) return malformed(ctx, e, h.type, size);
  if (!handled_type(h.type)) {
    ignored_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const std::span<const std::uint8_t> payload(data + kHeaderSize, size - kHeaderSize);
  // Fixed-size records are checked per datagram, so the reassembled sample is consistent.
  if (const std::size_t rec = record_size(h.type); rec && payload.size() != std::size_t{h.items} * rec)
    return malformed(ctx, DecodeError::BadItemCount, h.type, size);
  bool complete = false;
  Reassembler::Sample sample;
  const auto e = reassembler_.add(h, payload, arrival_ns, complete, sample);
  incomplete_.store(reassembler_.incomplete(), std::memory_order_relaxed);
  if (e != DecodeError::None) return malformed(ctx, e, h.type, size);
  if (complete) handle_sample(ctx, sample, arrival_ns);
}

void XsensTracker::handle_sample(core::TrackerContext& ctx, const Reassembler::Sample& s, std::int64_t arrival_ns) {
  const Header& h = s.header;
  Character& c = characters_[h.character];
  c.last_message_ns = arrival_ns;
  DecodeError e = DecodeError::None;
  switch (h.type) {
    case 2:
      if (config_.pose_type == PoseType::Euler) return;
      e = decode_pose_quaternion(s.payload, s.items, pose_);
      if (e == DecodeError::None) {
        c.last_quaternion_ns = arrival_ns;
        add_pose(ctx, h, true, arrival_ns);
      }
      break;
    case 1:
      if (config_.pose_type == PoseType::Quaternion) return;
      if (config_.pose_type == PoseType::Auto && c.last_quaternion_ns >= 0 &&
          arrival_ns - c.last_quaternion_ns < kPreferQuaternionNs)
        return;
      e = decode_pose_euler(s.payload, s.items, config_.euler_position_scale, pose_);
      if (e == DecodeError::None) add_pose(ctx, h, false, arrival_ns);
      break;
    case 3: {
      std::size_t n = 0;
      e = decode_points(s.payload, s.items, n);
      if (e == DecodeError::None) points_.store(n, std::memory_order_relaxed);
      break;
    }
    case 12: {
      char name[sizeof(c.name)];
      e = decode_meta_name(s.payload, name, sizeof(name));
      if (e == DecodeError::None && name[0] && std::strcmp(name, c.name) != 0) {
        std::memcpy(c.name, name, sizeof(name));
        c.name_text.set(name);  // allocates, but only when a character's name changes
        c.seen.store(true, std::memory_order_relaxed);
      }
      break;
    }
    case 13: {
      NullPose np;
      e = decode_scale(s.payload, np);
      if (e == DecodeError::None) {
        c.reference = reference_from_null_pose(np);
        c.has_scale.store(true, std::memory_order_relaxed);
      }
      break;
    }
    case 25: {
      std::int64_t ms = -1;
      e = decode_timecode(s.payload, ms);
      if (e == DecodeError::None && ms >= 0) timecode_ms_.store(ms, std::memory_order_relaxed);
      break;
    }
    default: break;
  }
  if (e != DecodeError::None) malformed(ctx, e, h.type, s.payload.size() + kHeaderSize);
}

void XsensTracker::add_pose(core::TrackerContext& ctx, const Header& h, bool quaternion, std::int64_t arrival_ns) {
  Character& c = characters_[h.character];
  const std::uint64_t restarts = c.sequence.restarts();
  if (const std::uint32_t lost = c.sequence.update(h.sample, arrival_ns))
    ctx.stats().gaps.fetch_add(lost, std::memory_order_relaxed);
  if (c.sequence.restarts() != restarts) sequence_restarts_.fetch_add(1, std::memory_order_relaxed);
  c.last_sample.store(h.sample, std::memory_order_relaxed);
  c.samples.fetch_add(1, std::memory_order_relaxed);
  c.seen.store(true, std::memory_order_relaxed);

  int slot = -1;  // an Euler skeleton of this character to replace with the quaternion one
  if (open_) {
    bool boundary = h.sample != key_sample_;
    if (!boundary && frame_) {
      for (std::size_t i = 0; i < frame_->skeleton_count; ++i) {
        if (frame_character_[i] != h.character) continue;
        if (quaternion && !frame_quaternion_[i]) slot = static_cast<int>(i);
        else boundary = true;  // the same character twice: MVN restarted or does not count
      }
      if (slot < 0 && frame_->skeleton_count >= core::kMaxSkeletonsPerFrame) boundary = true;
    }
    if (boundary) {
      flush(ctx);
      slot = -1;
    }
  }
  if (!open_) {
    open_ = true;
    key_sample_ = h.sample;
    frame_ = ctx.begin_frame();
    if (frame_) {
      frame_->sequence = h.sample;
      frame_->receive_time_ns = arrival_ns;
      frame_->source_time_ns = std::int64_t{h.time_ms} * 1'000'000;
    }
  }
  if (!frame_) return;
  core::Skeleton* s = nullptr;
  if (slot >= 0) {
    s = &frame_->skeletons[static_cast<std::size_t>(slot)];
  } else {
    s = frame_->add_skeleton();
    if (!s) return;
    slot = frame_->skeleton_count - 1;
  }
  s->source_id = h.character;
  to_skeleton(pose_, c.reference, *s);
  frame_character_[static_cast<std::size_t>(slot)] = h.character;
  frame_quaternion_[static_cast<std::size_t>(slot)] = quaternion;
  // Publish at once when every active character is in; an Euler-only skeleton may still
  // be replaced by its quaternion pose, so only quaternion (or Euler-only) frames close.
  std::size_t active = 0;
  for (const auto& ch : characters_) active += ch.last_message_ns >= 0 && arrival_ns - ch.last_message_ns < kActiveCharacterNs;
  const bool replaceable = !quaternion && config_.pose_type == PoseType::Auto;
  if (frame_->skeleton_count >= active && !replaceable) flush(ctx);
}

void XsensTracker::flush(core::TrackerContext& ctx) {
  if (frame_) ctx.publish();
  frame_ = nullptr;
  open_ = false;
}

nlohmann::json XsensTracker::info() const {
  nlohmann::json chars = nlohmann::json::array();
  for (std::size_t i = 0; i < characters_.size(); ++i) {
    const Character& c = characters_[i];
    if (!c.seen.load(std::memory_order_relaxed)) continue;
    chars.push_back({{"id", i},
                     {"name", c.name_text.get()},
                     {"samples", c.samples.load(std::memory_order_relaxed)},
                     {"last_sample", c.last_sample.load(std::memory_order_relaxed)},
                     {"scale_info", c.has_scale.load(std::memory_order_relaxed)}});
  }
  const char* pose = config_.pose_type == PoseType::Auto ? "auto"
                     : config_.pose_type == PoseType::Quaternion ? "quaternion" : "euler";
  nlohmann::json j = {
      {"bound", local_.to_string()},
      {"port", local_.port},
      {"pose_type", pose},
      {"datagrams", batch_.datagrams()},
      {"ignored_datagrams", ignored_.load(std::memory_order_relaxed)},
      {"incomplete_samples", incomplete_.load(std::memory_order_relaxed)},
      {"sequence_restarts", sequence_restarts_.load(std::memory_order_relaxed)},
      {"points", points_.load(std::memory_order_relaxed)},
      {"characters", chars},
  };
  const std::int64_t tc = timecode_ms_.load(std::memory_order_relaxed);
  j["timecode"] = nullptr;
  if (tc >= 0)
    j["timecode"] = fmt::format("{:02}:{:02}:{:02}.{:03}", tc / 3600000, tc / 60000 % 60, tc / 1000 % 60, tc % 1000);
  return j;
}

}  // namespace mh::trackers::xsens

void mh_register_tracker_xsens(mh::core::Registry& r) {
  using namespace mh::trackers::xsens;
  r.trackers.add(mh::core::TrackerType{
      .id = "xsens",
      .name = "Xsens MVN",
      .description = "Xsens MVN Analyze/Animate real-time network stream (UDP, MXTP pose/quaternion, Euler, "
                     "scale info, meta data, time code); several characters",
      .params = param_specs(),
      .create = [](const mh::core::Params& p, const mh::core::FactoryEnv&) -> std::unique_ptr<mh::core::Tracker> {
        return std::make_unique<XsensTracker>(parse_config(p));
      },
      // Inertial suit: excellent rotations, positions drift over time.
      .accuracy = mh::core::AccuracyProfile::uniform(0.5f, 4.0f),
  });
}
