// The "vmc" tracker: receives the VMC protocol (OSC over UDP, default port 39539) from
// VSeeFace, VirtualMotionCapture, Warudo, phone/webcam trackers, and publishes one hub
// skeleton per sender (up to kMaxSenders senders, told apart by address:port).
//
// A frame is published at the end of each bundle that carried bone or root data, on
// /VMC/Ext/T, before a bone that repeats (senders that do not bundle), or 5 ms after the
// last datagram of an unfinished frame. Nothing is published while the sender reports
// /VMC/Ext/OK loaded = 0. Frame::sequence counts published frames per sender,
// source_time_ns = the last /VMC/Ext/T (s) when sent, Skeleton::source_id =
// ip << 16 | port of the sender. VMC has no frame counter, so stats.gaps stays 0.
//
// Served by net::receive_loop (from the hub's network loop, or the tracker thread without
// one), with a timer only while a frame is unfinished: an idle tracker costs no wake-up.
// The socket is bound at construction. Thread-safety: run() on the tracker thread, its
// handler on the thread serving the socket (one at a time), info() from any thread.
#pragma once

#include <array>
#include <atomic>
#include <vector>

#include "core/tracker.hpp"
#include "net/udp_receiver.hpp"
#include "net/udp_socket.hpp"
#include "trackers/vmc/vmc_protocol.hpp"

namespace mh::trackers::vmc {

std::vector<core::ParamSpec> param_specs();

struct Config {
  net::BindOptions bind;
  SolveOptions solve;
};
Config parse_config(const core::Params& params);  // throws core::ConfigError

class VmcTracker : public core::Tracker {
 public:
  static constexpr std::size_t kMaxSenders = 4;

  explicit VmcTracker(Config config);  // binds; throws core::ConfigError

  void run(core::TrackerContext& ctx) override;
  nlohmann::json info() const override;
  net::Endpoint local_endpoint() const { return local_; }

 private:
  struct Sender {
    std::uint64_t key = 0;  // ip << 16 | port, 0 = free
    AvatarState state;
    bool pending = false;
    std::int64_t first_ns = 0, last_ns = 0;
    std::uint64_t sequence = 0;
    // Mirrors for info().
    std::atomic<std::uint64_t> info_key{0}, frames{0};
    std::atomic<int> loaded{-1}, calibration_state{-1}, calibration_mode{-1}, tracking{-1};
    std::atomic<bool> positions_sent{false};
  };
  Sender* sender_for(std::uint64_t key, std::int64_t now_ns);
  void publish(core::TrackerContext& ctx, Sender& s);
  void handle_datagram(core::TrackerContext& ctx, const net::Datagram& d);

  Config config_;
  net::UdpSocket socket_;
  net::Endpoint local_;
  std::array<Sender, kMaxSenders> senders_;
  net::DatagramBatch batch_;  // receive buffers, allocated once (64 KiB each: too big for the stack)
  int runs_ = 0;
  std::atomic<std::uint64_t> ignored_{0}, bad_messages_{0}, rejected_senders_{0};
};

}  // namespace mh::trackers::vmc
