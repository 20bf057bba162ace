#include "outputs/mmh_osc/mmh_osc_output.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <charconv>
#include <cstring>
#include <limits>

#include "core/registry.hpp"
#include "core/time.hpp"

namespace mh::outputs::mmh_osc {

using core::ParamSpec;
using core::ParamType;
namespace mmh = net::mmh;

std::string layout_rename_warning(std::string_view layout_name) {
  const auto renamed = mmh::renamed_layout(layout_name);
  if (renamed.empty()) return {};
  // Say which consumer each layout is for: "seed" was the default before, and a user with
  // the original Unity plug-in who kept it explicitly needs to learn that it is the wrong one.
  return fmt::format(
      "mmh-osc output: quaternion_layout = \"{}\" is the former name of \"{}\" (same bytes); use \"{}\". "
      "The original MotionHub Unity plug-in needs \"motionhub-unity-plugin\" (the default); \"xyzw\" is the "
      "standard x, y, z, w order for new consumers",
      layout_name, renamed, renamed);
}

std::vector<ParamSpec> param_specs() {
  return {
      {.key = "host", .type = ParamType::String, .default_value = "127.0.0.1",
       .description = "Destination host or address (unicast, broadcast or multicast); ignored when targets is set"},
      {.key = "port", .type = ParamType::Int, .default_value = 7000,
       .description = "Destination UDP port; also the port of targets given without one", .min = 1, .max = 65535},
      {.key = "targets", .type = ParamType::StringList, .default_value = nlohmann::json::array(),
       .description = "Destinations as \"host:port\" or \"host\"; when not empty, used instead of host/port"},
      {.key = "quaternion_layout", .type = ParamType::String, .default_value = std::string(kDefaultLayoutName),
       .description = "Rotation slot order. \"motionhub-unity-plugin\": the original MotionHub sender's bytes, "
                      "for the original MotionHub Unity plug-in (it then shows the correct pose); \"xyzw\": "
                      "standard qx, qy, qz, qw of the hub-space rotation, for new consumers. Former names "
                      "\"legacy-unity-plugin\" and \"seed\" still work (same bytes) with a warning",
       .choices = {"motionhub-unity-plugin", "xyzw", "legacy-unity-plugin", "seed"}},
      {.key = "ttl", .type = ParamType::Int, .default_value = 1,
       .description = "Multicast TTL (1 = local network only)", .min = 0, .max = 255},
      {.key = "multicast_loop", .type = ParamType::Bool, .default_value = true,
       .description = "Deliver multicast datagrams to listeners on this machine too"},
      {.key = "broadcast", .type = ParamType::Bool, .default_value = false,
       .description = "Enable SO_BROADCAST even when no destination is detected as a broadcast address"},
      {.key = "trackers", .type = ParamType::StringList, .default_value = nlohmann::json::array(),
       .description = "Tracker ids to send (e.g. [\"1\", \"3\"]); empty = all trackers"},
  };
}

Config parse_config(const core::Params& params) {
  Config c;
  const auto port = static_cast<std::uint16_t>(params.get<int>("port"));
  const auto targets = params.get<std::vector<std::string>>("targets");
  try {
    if (targets.empty()) {
      c.destinations.push_back(net::resolve_host(params.get<std::string>("host"), port));
    }
  } catch (const net::NetError& e) {
    throw core::ConfigError("host", e.what());
  }
  for (const auto& t : targets) {
    try {
      c.destinations.push_back(net::resolve(t, port));
    } catch (const net::NetError& e) {
      throw core::ConfigError("targets", e.what());
    }
  }
  const auto layout_name = params.get<std::string>("quaternion_layout");
  const auto layout = mmh::layout_from_name(layout_name);
  if (!layout)
    throw core::ConfigError("quaternion_layout", "expected \"motionhub-unity-plugin\" (the original MotionHub "
                                                 "Unity plug-in) or \"xyzw\" (new consumers), got \"" +
                                                     layout_name + "\"");
  c.layout = *layout;
  c.layout_warning = layout_rename_warning(layout_name);
  if (!c.layout_warning.empty()) spdlog::warn("{}", c.layout_warning);
  c.send.multicast_ttl = params.get<int>("ttl");
  c.send.multicast_loop = params.get<bool>("multicast_loop");
  c.send.broadcast = params.get<bool>("broadcast");
  for (const auto& t : params.get<std::vector<std::string>>("trackers")) {
    unsigned v = 0;
    const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (t.empty() || ec != std::errc() || ptr != t.data() + t.size() || v > 65535)
      throw core::ConfigError("trackers", "'" + t + "' is not a tracker id (0-65535)");
    c.trackers.push_back(static_cast<core::TrackerId>(v));
  }
  return c;
}

MmhOscOutput::MmhOscOutput(Config config) : config_(std::move(config)) {
  for (const auto id : config_.trackers) wanted_.set(id);
}

void MmhOscOutput::start() {
  if (socket_.is_open()) return;
  try {
    socket_ = net::UdpSocket::open_sender(config_.send, config_.destinations);
  } catch (const net::NetError& e) {
    throw core::ConfigError("host", e.what());
  }
}

void MmhOscOutput::stop() { socket_.close(); }

void MmhOscOutput::count_send_failure(const net::SendResult& r, const net::Endpoint& to) {
  if (r.status == net::SendStatus::WouldBlock) {
    bump(dropped_);  // full send buffer: drop rather than stall the hub
    return;
  }
  bump(send_errors_);
  std::uint64_t suppressed = 0;
  if (error_limit_.allow(suppressed)) {
    char ip[16];
    char text[160];
    const auto res = fmt::format_to_n(text, sizeof(text) - 1, "mmh-osc: send to {}:{} failed: {}",
                                      to.format_ip(ip, sizeof(ip)), to.port, std::strerror(r.error));
    *res.out = '\0';
    last_error_.set(text);
    spdlog::warn("{}{}", text, suppressed ? fmt::format(" ({} more since last report)", suppressed) : std::string());
  }
}

void MmhOscOutput::on_frame(const core::Frame& frame) {
  if (!socket_.is_open()) return;
  if (!config_.trackers.empty() && !wanted_.test(frame.tracker_id)) {
    bump(filtered_);
    return;
  }
  bump(frames_);
  const auto frame_index = static_cast<std::int32_t>(static_cast<std::uint32_t>(frame.sequence));
  const std::size_t count = std::min<std::size_t>(frame.skeleton_count, core::kMaxSkeletonsPerFrame);
  if (queued_ + count > kMaxDatagrams) flush();
  for (std::size_t i = 0; i < count; ++i) {
    const core::Skeleton& s = frame.skeletons[i];
    // 65535*1000+999 still fits an int32: the documented id scheme never overflows here.
    static_assert(std::int64_t{std::numeric_limits<core::TrackerId>::max()} * 1000 + core::kMaxSkeletonId <=
                  std::numeric_limits<std::int32_t>::max());
    const auto wire_id = static_cast<std::int32_t>(std::int32_t{frame.tracker_id} * 1000 + s.id);
    const std::size_t q = queued_++;
    const std::size_t n = mmh::encode(s, wire_id, s.posture, frame_index, config_.layout, bufs_[q], sizeof(bufs_[q]));
    out_[q] = {bufs_[q], n};
    receive_ns_[q] = frame.receive_time_ns;
  }
  bump(skeletons_, count);
  if (!batching_) flush();
}

void MmhOscOutput::batch_until_flush(bool on) {
  if (!on) flush();
  batching_ = on;
}

void MmhOscOutput::flush() {
  const std::size_t count = queued_;
  if (count == 0) return;
  queued_ = 0;
  if (!socket_.is_open()) return;
  // Every queued datagram to each destination in one sendmmsg: one syscall per pass (or
  // frame) and destination instead of one per skeleton.
  for (const auto& to : config_.destinations) {
    const std::size_t sent = socket_.send_batch(std::span(out_.data(), count), to, std::span(results_.data(), count));
    bump(datagrams_, sent);
    for (std::size_t i = 0; i < count; ++i) {
      if (results_[i].status == net::SendStatus::Ok) bump(bytes_, out_[i].size);
      else count_send_failure(results_[i], to);
    }
  }
  const std::int64_t now = core::now_ns();
  for (std::size_t i = 0; i < count; ++i)  // one sample per skeleton
    if (receive_ns_[i] > 0) latency_.record(now - receive_ns_[i]);
}

nlohmann::json MmhOscOutput::status() const {
  nlohmann::json dest = nlohmann::json::array();
  for (const auto& d : config_.destinations) dest.push_back(d.to_string());
  const auto us = [&](double q) { return static_cast<double>(latency_.percentile(q)) / 1000.0; };
  return {
      {"destinations", dest},
      {"quaternion_layout", std::string(mmh::name(config_.layout))},
      {"config_warning", config_.layout_warning},
      {"frames", frames_.load(std::memory_order_relaxed)},
      {"skeletons", skeletons_.load(std::memory_order_relaxed)},
      {"datagrams", datagrams_.load(std::memory_order_relaxed)},
      {"bytes", bytes_.load(std::memory_order_relaxed)},
      {"send_errors", send_errors_.load(std::memory_order_relaxed)},
      {"dropped", dropped_.load(std::memory_order_relaxed)},
      {"filtered_frames", filtered_.load(std::memory_order_relaxed)},
      {"last_error", last_error_.get()},
      {"latency_us", {{"count", latency_.count()}, {"p50", us(0.5)}, {"p99", us(0.99)}, {"p999", us(0.999)}}},
  };
}

}  // namespace mh::outputs::mmh_osc

void mh_register_output_mmh_osc(mh::core::Registry& r) {
  using namespace mh::outputs::mmh_osc;
  r.outputs.add(mh::core::OutputType{
      .id = "mmh-osc",
      .name = "MMH OSC",
      .description = "Streams every skeleton as one MotionHub OSC datagram (/mh/skeleton/, 171 arguments) "
                     "over UDP to one or more destinations (unicast, broadcast, multicast)",
      .params = param_specs(),
      .create = [](const mh::core::Params& p, const mh::core::FactoryEnv&) -> std::unique_ptr<mh::core::Output> {
        return std::make_unique<MmhOscOutput>(parse_config(p));
      },
  });
}
