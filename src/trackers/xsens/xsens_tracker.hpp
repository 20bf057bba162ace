// The "xsens" tracker: receives the Xsens MVN real-time network stream (UDP, default
// port 9763) and publishes one hub skeleton per MVN character.
//
// Samples split over several datagrams are reassembled (xsens::Reassembler); pose
// messages of one sample counter are grouped into one Frame, published as soon as every
// character heard from in the last second is in, else when the sample counter changes, a
// character repeats, or no datagram followed for 2 ms. Frame::sequence =
// sample counter, source_time_ns = the header's time code (ms since the start of the
// recording), Skeleton::source_id = character id. Scale info (type 13) sets a character's
// null-pose reference, meta data (12) its name, time code (25) is shown in info(); point
// positions (03) are validated and counted but not mapped to joints. With pose_type
// "auto" a quaternion stream (02) wins over Euler (01) when MVN sends both.
// Gaps: per character, sample counters that never produced a pose (lost datagrams,
// incomplete samples), summed over characters; an implausible jump of the counter (MVN
// restarted, a corrupt header) is a restart (core::SequenceGaps, info "sequence_restarts").
// Samples with a NaN, an out-of-range position or a non-unit orientation are malformed
// (the decoders check every record), and so is any datagram whose decode path throws.
//
// Served by net::receive_loop (from the hub's network loop, or the tracker thread without
// one), with a timer only while a frame is open or a sample is incomplete: an idle tracker
// costs no wake-up. The socket is bound at construction (a port in use is a ConfigError at
// creation; tests bind port 0). Thread-safety: run() on the tracker thread, its handler on
// the thread serving the socket (one at a time), info() from any thread.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <vector>

#include "core/sequence.hpp"
#include "core/tracker.hpp"
#include "net/udp_receiver.hpp"
#include "net/udp_socket.hpp"
#include "trackers/xsens/xsens_protocol.hpp"

namespace mh::trackers::xsens {

std::vector<core::ParamSpec> param_specs();

enum class PoseType : std::uint8_t { Auto, Quaternion, Euler };

struct Config {
  net::BindOptions bind;
  PoseType pose_type = PoseType::Auto;
  float euler_position_scale = 1.0f;  // Euler (01) position units to metres
  std::int64_t reassembly_timeout_ns = 100'000'000;
};
// Throws core::ConfigError naming the key on a bad value.
Config parse_config(const core::Params& params);

class XsensTracker : public core::Tracker {
 public:
  explicit XsensTracker(Config config);  // binds; throws core::ConfigError

  void run(core::TrackerContext& ctx) override;
  nlohmann::json info() const override;
  net::Endpoint local_endpoint() const { return local_; }

 private:
  void handle_datagram(core::TrackerContext& ctx, const std::uint8_t* data, std::size_t size,
                       std::int64_t arrival_ns);
  void handle_sample(core::TrackerContext& ctx, const Reassembler::Sample& s, std::int64_t arrival_ns);
  void add_pose(core::TrackerContext& ctx, const Header& h, bool quaternion, std::int64_t arrival_ns);
  void flush(core::TrackerContext& ctx);
  void malformed(core::TrackerContext& ctx, DecodeError e, std::uint8_t type, std::size_t size);

  Config config_;
  net::UdpSocket socket_;
  net::Endpoint local_;
  net::DatagramBatch batch_;  // receive buffers, allocated here
  Reassembler reassembler_;
  std::chrono::milliseconds expiry_wait_;  // reassembly timeout + 1 ms, rounded up
  BodyPose pose_;  // decode target, reused
  int runs_ = 0;

  struct Character {
    std::atomic<bool> seen{false};
    std::atomic<std::uint64_t> samples{0};
    std::atomic<std::uint32_t> last_sample{0};
    std::atomic<bool> has_scale{false};
    core::SequenceGaps sequence;  // gap counting (receive-loop thread)
    std::int64_t last_quaternion_ns = -1;
    std::int64_t last_message_ns = -1;  // any message type
    Reference reference;  // receive-loop thread only
    char name[64] = {};
    core::SharedText name_text;  // written when the name changes (rare)
  };
  std::array<Character, 256> characters_;

  // The sample being grouped (receive-loop thread only).
  bool open_ = false;
  core::Frame* frame_ = nullptr;  // nullptr while open_: hub behind, frame dropped
  std::uint32_t key_sample_ = 0;
  std::array<std::uint8_t, core::kMaxSkeletonsPerFrame> frame_character_{};
  std::array<bool, core::kMaxSkeletonsPerFrame> frame_quaternion_{};

  std::atomic<std::uint64_t> ignored_{0}, incomplete_{0}, points_{0}, sequence_restarts_{0};
  std::atomic<std::int64_t> timecode_ms_{-1};
};

}  // namespace mh::trackers::xsens
