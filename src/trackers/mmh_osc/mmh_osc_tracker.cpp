#include "trackers/mmh_osc/mmh_osc_tracker.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cstring>

#include "core/decode_guard.hpp"
#include "core/registry.hpp"
#include "core/time.hpp"

namespace mh::trackers::mmh_osc {

using core::ParamSpec;
using core::ParamType;
namespace mmh = net::mmh;

namespace {
// Larger than any MMH datagram, so an oversize one is seen as such and not as truncated.
constexpr std::size_t kRecvBufferSize = 2048;
// Datagrams taken per recvmmsg: a sender frame of up to 16 bodies in one syscall.
constexpr std::size_t kRecvBatch = 16;
}  // namespace

std::vector<ParamSpec> param_specs() {
  return {
      {.key = "host", .type = ParamType::String, .default_value = "0.0.0.0",
       .description = "Local address to bind (0.0.0.0 = every interface)"},
      {.key = "port", .type = ParamType::Int, .default_value = 7000,
       .description = "UDP port to listen on (0 = any free port)", .min = 0, .max = 65535},
      {.key = "multicast_group", .type = ParamType::String, .default_value = "",
       .description = "Multicast group to join (224.0.0.0/4), empty for none"},
      {.key = "multicast_interface", .type = ParamType::String, .default_value = "",
       .description = "Local address of the interface to join the group on (empty = system default)"},
      // The mmh-osc output's default, so two hubs chained with default settings agree.
      {.key = "quaternion_layout", .type = ParamType::String, .default_value = "motionhub-unity-plugin",
       .description = "Rotation slot layout the sender uses: \"motionhub-unity-plugin\" (the mmh-osc output's "
                      "default and the original MotionHub sender's) or \"xyzw\"; former names "
                      "\"legacy-unity-plugin\" and \"seed\" still work",
       .choices = {"motionhub-unity-plugin", "xyzw", "legacy-unity-plugin", "seed"}},
  };
}

Config parse_config(const core::Params& params) {
  Config c;
  c.bind.address = params.get<std::string>("host");
  c.bind.port = static_cast<std::uint16_t>(params.get<int>("port"));
  c.bind.multicast_group = params.get<std::string>("multicast_group");
  c.bind.multicast_interface = params.get<std::string>("multicast_interface");
  const auto layout_name = params.get<std::string>("quaternion_layout");
  const auto layout = mmh::layout_from_name(layout_name);
  if (!layout) throw core::ConfigError("quaternion_layout", "expected \"motionhub-unity-plugin\" or \"xyzw\"");
  if (const auto renamed = mmh::renamed_layout(layout_name); !renamed.empty())
    spdlog::warn("mmh-osc tracker: quaternion_layout = \"{}\" is the former name of \"{}\" (same decoding); use \"{}\"",
                 layout_name, renamed, renamed);
  c.layout = *layout;
  return c;
}

MmhOscTracker::MmhOscTracker(Config config) : config_(std::move(config)), batch_(kRecvBufferSize, kRecvBatch) {
  // Errors name host, port, multicast_group or multicast_interface; a port in use is retried.
  socket_ = net::bind_tracker_socket(config_.bind);
  local_ = socket_.local_endpoint();
}

void MmhOscTracker::run(core::TrackerContext& ctx) {
  // Datagrams queued while a previous run was stopped are stale; the first run keeps
  // what arrived since construction (milliseconds old).
  if (runs_++ > 0) net::discard_queued(socket_);
  open_ = false;
  frame_ = nullptr;

  struct Handler {
    MmhOscTracker& self;
    core::TrackerContext& ctx;
    mmh::Decoded decoded;
    // A frame is what one receive took of a sender frame: it is published as soon as the
    // socket is empty (no syscall: the batch tells), never held for datagrams not yet
    // received. Idle, no timer at all.
    std::chrono::milliseconds wait() const { return self.open_ ? std::chrono::milliseconds(0) : net::kWaitForever; }
    void on_idle() {
      if (self.open_) self.flush(ctx);
    }
    void on_datagram(const net::Datagram& d) {
      self.last_sender_.store((std::uint64_t{d.from.ip} << 16) | d.from.port, std::memory_order_relaxed);
      const auto result = mmh::decode_into(d.chars(), d.size, self.config_.layout, decoded);
      if (!result.ok()) return self.report_bad(ctx, result, d);
      // Whatever the rest of the path throws costs that datagram (malformed), never the tracker.
      try {
        self.handle(ctx, decoded, d.arrival_ns);
      } catch (const std::exception& e) {
        core::report_decode_exception(ctx, d.size, d.from.ip, d.from.port, e);
      }
    }
  } handler{*this, ctx, {}};
  net::receive_loop(ctx, socket_, batch_, handler);
  if (open_) flush(ctx);
}

void MmhOscTracker::report_bad(core::TrackerContext& ctx, const mmh::DecodeResult& result, const net::Datagram& d) {
  char why[256];
  char ip[16];
  const bool joint = result.joint >= 0 && result.joint < static_cast<int>(core::kJointCount);
  const bool detail = !result.detail.empty();
  const auto res = fmt::format_to_n(why, sizeof(why) - 1, "{}{}{}{}{}{}, {} bytes from {}:{}",
                                    mmh::describe(result.error), detail ? " (" : "", result.detail,
                                    detail ? ")" : "", joint ? " at joint " : "",
                                    joint ? core::kJoints[result.joint].name : std::string_view(), d.size,
                                    d.from.format_ip(ip, sizeof(ip)), d.from.port);
  *res.out = '\0';
  ctx.report_malformed(why);
}

void MmhOscTracker::handle(core::TrackerContext& ctx, const mmh::Decoded& d, std::int64_t arrival_ns) {
  const std::int32_t sender = d.wire_id / 1000;
  if (open_) {
    bool boundary = sender != key_sender_ || d.frame_index != key_index_;
    if (!boundary && frame_) {
      boundary = frame_->skeleton_count >= core::kMaxSkeletonsPerFrame;
      // The same body twice means a new sender frame even if the index did not move
      // (senders that do not count frames).
      for (std::size_t i = 0; i < frame_->skeleton_count && !boundary; ++i)
        boundary = frame_->skeletons[i].source_id == d.skeleton.source_id;
    }
    if (boundary) flush(ctx);
  }
  if (!open_) {
    count_gap(ctx, sender, d.frame_index, arrival_ns);
    open_ = true;
    key_sender_ = sender;
    key_index_ = d.frame_index;
    frame_ = ctx.begin_frame();  // nullptr: hub behind, counted as dropped; skip this frame
    if (frame_) {
      frame_->sequence = static_cast<std::uint32_t>(d.frame_index);
      frame_->receive_time_ns = arrival_ns;
    }
  }
  if (!frame_) return;
  if (core::Skeleton* s = frame_->add_skeleton()) *s = d.skeleton;
}

void MmhOscTracker::flush(core::TrackerContext& ctx) {
  if (frame_) ctx.publish();
  frame_ = nullptr;
  open_ = false;
}

void MmhOscTracker::count_gap(core::TrackerContext& ctx, std::int32_t sender, std::int32_t frame_index,
                              std::int64_t arrival_ns) {
  const auto index = static_cast<std::uint32_t>(frame_index);  // wraps like the sender's int32 counter
  for (auto& s : senders_) {
    if (s.sender != sender) continue;
    // A repeat (0) continues a frame split over 16+ bodies.
    const std::uint64_t restarts = s.sequence.restarts();
    if (const std::uint32_t lost = s.sequence.update(index, arrival_ns))
      ctx.stats().gaps.fetch_add(lost, std::memory_order_relaxed);
    if (s.sequence.restarts() != restarts) sequence_restarts_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  SenderIndex& slot = senders_[next_sender_slot_];
  slot.sender = sender;
  slot.sequence.reset();
  slot.sequence.update(index, arrival_ns);
  next_sender_slot_ = (next_sender_slot_ + 1) % senders_.size();
}

nlohmann::json MmhOscTracker::info() const {
  nlohmann::json j = {
      {"bound", local_.to_string()},
      {"port", local_.port},
      {"quaternion_layout", std::string(mmh::name(config_.layout))},
      {"datagrams", batch_.datagrams()},
      {"sequence_restarts", sequence_restarts_.load(std::memory_order_relaxed)},
  };
  if (!config_.bind.multicast_group.empty()) j["multicast_group"] = config_.bind.multicast_group;
  const std::uint64_t last = last_sender_.load(std::memory_order_relaxed);
  j["last_sender"] = nullptr;
  if (last)
    j["last_sender"] =
        net::Endpoint{static_cast<std::uint32_t>(last >> 16), static_cast<std::uint16_t>(last & 0xffff)}.to_string();
  return j;
}

}  // namespace mh::trackers::mmh_osc

void mh_register_tracker_mmh_osc(mh::core::Registry& r) {
  using namespace mh::trackers::mmh_osc;
  r.trackers.add(mh::core::TrackerType{
      .id = "mmh-osc",
      .name = "MMH OSC receiver",
      .description = "Receives MotionHub OSC skeletons (/mh/skeleton/) over UDP, e.g. from another hub's "
                     "mmh-osc output; unicast, broadcast or multicast",
      .params = param_specs(),
      .create = [](const mh::core::Params& p, const mh::core::FactoryEnv&) -> std::unique_ptr<mh::core::Tracker> {
        return std::make_unique<MmhOscTracker>(parse_config(p));
      },
      // Another hub's output, of trackers this hub cannot see: the neutral weight (a group
      // sets member_types to the sending tracker's type for its profile).
      .accuracy = mh::core::AccuracyProfile::neutral(),
  });
}
