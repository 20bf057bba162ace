#include "trackers/vmc/vmc_tracker.hpp"

#include <fmt/format.h>

#include <cstring>

#include "core/decode_guard.hpp"
#include "core/registry.hpp"
#include "core/sanitize.hpp"
#include "core/time.hpp"

namespace mh::trackers::vmc {

using core::ParamSpec;
using core::ParamType;

namespace {
// VMC bundles with every humanoid bone, fingers and blend shapes stay well below this.
constexpr std::size_t kRecvBufferSize = 64 * 1024;
constexpr std::size_t kRecvBatch = 4;  // datagrams per recvmmsg (unbundled senders send many small ones)
// An unbundled frame is closed when no datagram followed for this long.
constexpr auto kSettle = std::chrono::milliseconds(5);
// A sender silent this long gives its slot to a new one.
constexpr std::int64_t kSenderTimeoutNs = 2'000'000'000;
}  // namespace

std::vector<ParamSpec> param_specs() {
  return {
      {.key = "host", .type = ParamType::String, .default_value = "0.0.0.0",
       .description = "Local address to bind (0.0.0.0 = every interface)"},
      {.key = "port", .type = ParamType::Int, .default_value = kDefaultPort,
       .description = "UDP port the VMC performer sends to (39539 by convention; 0 = any free port)",
       .min = 0, .max = 65535},
      {.key = "bone_positions", .type = ParamType::String, .default_value = "auto",
       .description = "Bone offsets: \"sent\" (the local positions in /VMC/Ext/Bone/Pos), \"default\" "
                      "(T-pose offsets of a person of `height`), or \"auto\" (sent unless all are zero)",
       .choices = {"auto", "sent", "default"}},
      {.key = "height", .type = ParamType::Double, .default_value = 1.7,
       .description = "Standing height of the default skeleton used when bone positions are not sent",
       .unit = "m", .min = 0.5, .max = 2.5},
      {.key = "root_scale_offset", .type = ParamType::Bool, .default_value = true,
       .description = "Apply the v2.1 /VMC/Ext/Root/Pos MR scale and offset"},
  };
}

Config parse_config(const core::Params& params) {
  Config c;
  c.bind.address = params.get<std::string>("host");
  c.bind.port = static_cast<std::uint16_t>(params.get<int>("port"));
  c.bind.receive_buffer_bytes = 1 << 20;
  const auto bp = params.get<std::string>("bone_positions");
  if (bp == "auto") c.solve.positions = BonePositions::Auto;
  else if (bp == "sent") c.solve.positions = BonePositions::Sent;
  else if (bp == "default") c.solve.positions = BonePositions::Default;
  else throw core::ConfigError("bone_positions", "expected \"auto\", \"sent\" or \"default\"");
  c.solve.default_offset = default_offsets(static_cast<float>(params.get<double>("height")));
  c.solve.apply_root_scale_offset = params.get<bool>("root_scale_offset");
  return c;
}

VmcTracker::VmcTracker(Config config) : config_(std::move(config)), batch_(kRecvBufferSize, kRecvBatch) {
  // Errors name host or port; a port in use is retried by the hub.
  socket_ = net::bind_tracker_socket(config_.bind);
  local_ = socket_.local_endpoint();
}

VmcTracker::Sender* VmcTracker::sender_for(std::uint64_t key, std::int64_t now_ns) {
  Sender* free = nullptr;
  for (auto& s : senders_) {
    if (s.key == key) return &s;
    if (!free && (s.key == 0 || now_ns - s.last_ns > kSenderTimeoutNs)) free = &s;
  }
  if (!free) return nullptr;
  free->key = key;
  free->state = AvatarState{};
  free->pending = false;
  free->sequence = 0;
  free->info_key.store(key, std::memory_order_relaxed);
  free->frames.store(0, std::memory_order_relaxed);
  return free;
}

void VmcTracker::run(core::TrackerContext& ctx) {
  if (runs_++ > 0) net::discard_queued(socket_);  // datagrams queued while stopped are stale
  for (auto& s : senders_) s.pending = false;
  struct Handler {
    VmcTracker& self;
    core::TrackerContext& ctx;
    std::chrono::milliseconds wait() const {
      bool any_pending = false;
      for (const auto& s : self.senders_) any_pending |= s.pending;
      return any_pending ? kSettle : net::kWaitForever;  // nothing to close: no wake-up
    }
    void on_idle() {
      for (auto& s : self.senders_)
        if (s.pending) self.publish(ctx, s);
    }
    void on_error() {}  // a socket error is no end of a frame
    void on_datagram(const net::Datagram& d) {
      // Whatever the decode path throws costs that datagram (malformed), never the tracker.
      try {
        self.handle_datagram(ctx, d);
      } catch (const std::exception& e) {
        core::report_decode_exception(ctx, d.size, d.from.ip, d.from.port, e);
      }
    }
  } handler{*this, ctx};
  net::receive_loop(ctx, socket_, batch_, handler);
}

void VmcTracker::handle_datagram(core::TrackerContext& ctx, const net::Datagram& d) {
  const char* buf = d.chars();
  const std::int64_t arrival = d.arrival_ns;
  const std::uint64_t key = (std::uint64_t{d.from.ip} << 16) | d.from.port;
  Sender* s = sender_for(key, arrival);
  if (!s) {
    rejected_senders_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  s->last_ns = arrival;
  // A sender that does not bundle: a bone seen twice starts the next frame.
  if (d.size > 0 && buf[0] == '/' && s->pending) {
    if (const auto bone = peek_bone(buf, d.size); bone && s->state.updated.test(static_cast<std::size_t>(*bone)))
      publish(ctx, *s);
  }
  const PacketSummary sum = decode_packet(buf, d.size, s->state);
  ignored_.fetch_add(sum.ignored, std::memory_order_relaxed);
  if (sum.error != DecodeError::None) {
    bad_messages_.fetch_add(sum.bad_messages, std::memory_order_relaxed);
    char why[200];
    char ip[16];
    const auto res = fmt::format_to_n(why, sizeof(why) - 1, "{} ({} of the packet's messages), {} bytes from {}:{}",
                                      describe(sum.error), sum.bad_messages, d.size, d.from.format_ip(ip, sizeof(ip)),
                                      d.from.port);
    *res.out = '\0';
    ctx.report_malformed(why);
  }
  if (sum.ok) {
    s->loaded.store(s->state.loaded, std::memory_order_relaxed);
    s->calibration_state.store(s->state.calibration_state, std::memory_order_relaxed);
    s->calibration_mode.store(s->state.calibration_mode, std::memory_order_relaxed);
    s->tracking.store(s->state.tracking, std::memory_order_relaxed);
  }
  if (sum.bones > 0 || sum.root) {
    if (!s->pending) s->first_ns = arrival;
    s->pending = true;
  }
  if (s->pending && (sum.time || (sum.bundle && (sum.bones > 0 || sum.root)))) publish(ctx, *s);
}

void VmcTracker::publish(core::TrackerContext& ctx, Sender& s) {
  s.pending = false;
  const bool loaded = s.state.loaded != 0;  // -1 (never sent) counts as loaded
  const bool any_bone = s.state.bones[0].present || s.state.root_present;
  s.state.updated.reset();
  s.state.root_updated = false;
  if (!loaded || !any_bone) return;
  core::Frame* f = ctx.begin_frame();
  if (!f) return;
  f->receive_time_ns = s.first_ns;
  f->source_time_ns = s.state.time_s >= 0 ? core::seconds_to_ns(s.state.time_s) : core::kNoTime;
  core::Skeleton* sk = f->add_skeleton();
  sk->source_id = s.key;
  s.positions_sent.store(solve(s.state, config_.solve, *sk), std::memory_order_relaxed);
  // Every message was checked; the chain (scaled by the v2.1 MR scale) can still add up
  // beyond the position bound. Such a frame is malformed, never published.
  int joint = -1;
  if (const auto e = core::check_skeleton(*sk, joint); e != core::ValueError::None) {
    char why[160];
    const auto res = fmt::format_to_n(why, sizeof(why) - 1, "solved skeleton of sender {}: joint {}: {}", s.key,
                                      core::kJoints[joint].name, core::describe(e));
    *res.out = '\0';
    ctx.report_malformed(why);
    return;  // the frame from begin_frame() is reused
  }
  f->sequence = ++s.sequence;  // only published frames are counted: a rejected one leaves no hole
  ctx.publish();
  s.frames.fetch_add(1, std::memory_order_relaxed);
}

nlohmann::json VmcTracker::info() const {
  nlohmann::json senders = nlohmann::json::array();
  for (const auto& s : senders_) {
    const std::uint64_t key = s.info_key.load(std::memory_order_relaxed);
    if (!key) continue;
    const net::Endpoint ep{static_cast<std::uint32_t>(key >> 16), static_cast<std::uint16_t>(key & 0xffff)};
    auto opt = [](int v) { return v < 0 ? nlohmann::json(nullptr) : nlohmann::json(v); };
    senders.push_back({{"address", ep.to_string()},
                       {"source_id", key},
                       {"frames", s.frames.load(std::memory_order_relaxed)},
                       {"loaded", opt(s.loaded.load(std::memory_order_relaxed))},
                       {"calibration_state", opt(s.calibration_state.load(std::memory_order_relaxed))},
                       {"calibration_mode", opt(s.calibration_mode.load(std::memory_order_relaxed))},
                       {"tracking", opt(s.tracking.load(std::memory_order_relaxed))},
                       {"bone_positions", s.positions_sent.load(std::memory_order_relaxed) ? "sent" : "default"}});
  }
  return {
      {"bound", local_.to_string()},
      {"port", local_.port},
      {"datagrams", batch_.datagrams()},
      {"ignored_messages", ignored_.load(std::memory_order_relaxed)},
      {"bad_messages", bad_messages_.load(std::memory_order_relaxed)},
      {"rejected_senders", rejected_senders_.load(std::memory_order_relaxed)},
      {"senders", senders},
  };
}

}  // namespace mh::trackers::vmc

void mh_register_tracker_vmc(mh::core::Registry& r) {
  using namespace mh::trackers::vmc;
  r.trackers.add(mh::core::TrackerType{
      .id = "vmc",
      .name = "VMC protocol",
      .description = "Virtual Motion Capture protocol (OSC over UDP) from VSeeFace, VirtualMotionCapture, "
                     "Warudo, webcam and phone trackers: Unity humanoid bones to the hub skeleton",
      .params = param_specs(),
      .create = [](const mh::core::Params& p, const mh::core::FactoryEnv&) -> std::unique_ptr<mh::core::Tracker> {
        return std::make_unique<VmcTracker>(parse_config(p));
      },
      // VR trackers through an IK solver: head and hands better.
      .accuracy = mh::core::AccuracyProfile::uniform(0.5f, 1.0f).set_position(
          {mh::core::Joint::HandL, mh::core::Joint::HandR, mh::core::Joint::Head}, 2.0f),
  });
}
