// The "mmh-osc" output: one MMH OSC datagram per skeleton to one or more UDP destinations.
//
// Destinations: `targets` ("host:port" or "host", then `port` applies) if given, else
// host:port. Unicast, broadcast (255.255.255.255 or a local directed broadcast address,
// detected, or forced with `broadcast`) and multicast (224.0.0.0/4, `ttl`) all work from
// the one socket. Thread-safety: on_frame/start/stop on the hub thread; status() and
// destinations() from any thread. A frame's datagrams leave in one sendmmsg per destination.
#pragma once

#include <array>
#include <atomic>
#include <bitset>
#include <string>
#include <string_view>
#include <vector>

#include "core/output.hpp"
#include "core/stats.hpp"
#include "net/mmh_protocol.hpp"
#include "net/udp_socket.hpp"

namespace mh::outputs::mmh_osc {

std::vector<core::ParamSpec> param_specs();

// The default rotation slot order: the original MotionHub sender's, so the original
// MotionHub Unity plug-in shows the right pose with no setting (see mmh_protocol.hpp).
inline constexpr std::string_view kDefaultLayoutName = "motionhub-unity-plugin";
inline constexpr net::mmh::QuaternionLayout kDefaultLayout = net::mmh::QuaternionLayout::MotionHubUnityPlugin;

// For a former layout name ("seed", "legacy-unity-plugin"): the warning naming its
// replacement and which consumer wants which layout; empty for a current name.
std::string layout_rename_warning(std::string_view layout_name);

// What the params resolve to. Throws core::ConfigError naming the key on a bad value.
struct Config {
  std::vector<net::Endpoint> destinations;
  net::mmh::QuaternionLayout layout = kDefaultLayout;
  std::string layout_warning;  // set when the config used a former layout name
  net::SendOptions send;
  std::vector<core::TrackerId> trackers;  // empty: every tracker
};
Config parse_config(const core::Params& params);

class MmhOscOutput : public core::Output {
 public:
  explicit MmhOscOutput(Config config);

  void start() override;
  void stop() override;
  void on_frame(const core::Frame& frame) override;
  void batch_until_flush(bool on) override;
  void flush() override;
  nlohmann::json status() const override;

  const std::vector<net::Endpoint>& destinations() const { return config_.destinations; }

 private:
  void count_send_failure(const net::SendResult& r, const net::Endpoint& to);
  static void bump(std::atomic<std::uint64_t>& c, std::uint64_t n = 1) {
    // Single writer (the hub thread): a plain load/store is enough and cheaper than an RMW.
    c.store(c.load(std::memory_order_relaxed) + n, std::memory_order_relaxed);
  }

  Config config_;
  std::bitset<65536> wanted_;  // tracker ids to send, when config_.trackers is not empty
  net::UdpSocket socket_;
  // Encoded datagrams not sent yet (hub thread only): the frame being sent, or with
  // batching, the frames of the hub's pass until flush(); sent with one sendmmsg per
  // destination. A frame that would not fit sends what is queued first.
  static constexpr std::size_t kMaxDatagrams = 4 * core::kMaxSkeletonsPerFrame;
  alignas(8) char bufs_[kMaxDatagrams][net::mmh::kDatagramSize];
  std::array<net::OutDatagram, kMaxDatagrams> out_{};
  std::array<net::SendResult, kMaxDatagrams> results_{};
  std::array<std::int64_t, kMaxDatagrams> receive_ns_{};  // each queued datagram's frame receive time
  std::size_t queued_ = 0;
  bool batching_ = false;

  std::atomic<std::uint64_t> frames_{0}, skeletons_{0}, datagrams_{0}, bytes_{0};
  std::atomic<std::uint64_t> send_errors_{0}, dropped_{0}, filtered_{0};
  core::LatencyHistogram latency_;  // frame receive -> datagram sent, ns
  core::RateLimiter error_limit_;
  core::SharedText last_error_;
};

}  // namespace mh::outputs::mmh_osc
