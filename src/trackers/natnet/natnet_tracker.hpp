// The "natnet" tracker: receives OptiTrack Motive's NatNet stream (2.x, 3.x, 4.x) directly,
// without the NatNet SDK, and turns Motive skeletons (and rigid bodies standing in for
// joints) into hub skeletons.
//
// Two sockets: the data socket receives frames (multicast group, default 239.255.42.99, on
// the data port, default 1511; or unicast on that port); the command socket (ephemeral
// port) talks to the server's command port (1510): NAT_CONNECT until a server-info reply
// gives the server's NatNet version (the data version, unless the `version` parameter
// forces one), then NAT_REQUEST_MODELDEF until the model definitions arrive, again
// whenever a frame names a skeleton the model lacks or says tracked models changed
// (at most once a second), and a new connect when the server has been silent for 2 s, so a
// restarted Motive (possibly with another version) is picked up. Frames arriving on the
// command socket (some unicast set-ups) are handled like data-socket frames.
//
// Frame::sequence = Motive frame number; source_time_ns = the frame timestamp (s since
// Motive started streaming) in ns; Skeleton::source_id = Motive skeleton id, or
// kRigidBodySkeletonId for the skeleton built from rigid bodies alone. Gaps count frame
// numbers never seen (core::SequenceGaps: an implausible jump, such as a corrupt frame
// number, is a restart, info "sequence_restarts"). Frames that arrive before the version
// is known are dropped and counted (info "frames_before_version").
//
// Input that cannot hurt: command-channel replies (server info, model definitions,
// responses) are taken only from server_address:command_port, others are dropped and
// counted (info "foreign_replies"); frames with a non-finite, out-of-range or non-unit
// value, and anything a datagram makes the decode path throw, are malformed (counted,
// never published); names are shown as UTF-8 (Latin-1/1252 names converted).
//
// Both sockets and the timers (connect retries, model requests, unicast keep-alives,
// silence detection) are served by net::receive_loop: from the hub's network loop, or the
// tracker thread without one; no timer fires while nothing is due.
//
// Sockets are bound at construction (ConfigError naming the key). Thread-safety: run() on
// the tracker thread, its handler on the thread serving the sockets (one at a time);
// info() and the endpoint getters from any thread.
#pragma once

#include <array>
#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "core/sequence.hpp"
#include "core/tracker.hpp"
#include "net/udp_receiver.hpp"
#include "net/udp_socket.hpp"
#include "trackers/natnet/natnet_protocol.hpp"
#include "trackers/natnet/natnet_skeleton.hpp"

namespace mh::trackers::natnet {

inline constexpr std::uint64_t kRigidBodySkeletonId = 1ull << 32;

std::vector<core::ParamSpec> param_specs();

struct RigidBodyJoint {
  std::string key;  // rigid body name, or its id as a decimal number
  core::Joint joint;
};

struct Config {
  std::string server_address = "127.0.0.1";
  std::uint16_t command_port = 1510;
  std::string local_address = "0.0.0.0";
  bool multicast = true;
  std::string multicast_group = "239.255.42.99";
  std::uint16_t data_port = 1511;
  bool version_auto = true;
  Version version{3, 1, 0, 0};  // used when !version_auto
  BoneCoordinates bone_coordinates = BoneCoordinates::Local;
  UpAxis up_axis = UpAxis::Y;
  std::vector<RigidBodyJoint> rigid_bodies;
  std::string rigid_body_skeleton;  // skeleton name or id the rigid bodies augment ("" = own skeleton)
};
// Throws core::ConfigError naming the key on a bad value.
Config parse_config(const core::Params& params);
// "3.1", "2.9.0.0", ...; false if not a supported version.
bool parse_version(std::string_view text, Version& out);

class NatNetTracker : public core::Tracker {
 public:
  explicit NatNetTracker(Config config);  // binds both sockets; throws core::ConfigError
  ~NatNetTracker() override;

  void run(core::TrackerContext& ctx) override;
  nlohmann::json info() const override;

  net::Endpoint data_endpoint() const { return data_local_; }
  net::Endpoint command_endpoint() const { return command_local_; }

 private:
  void handle(core::TrackerContext& ctx, const net::Datagram& d);  // never throws
  void dispatch(core::TrackerContext& ctx, const net::Datagram& d);
  void on_server_info(core::TrackerContext& ctx, const std::uint8_t* p, std::size_t n);
  void on_model_def(core::TrackerContext& ctx, const std::uint8_t* p, std::size_t n);
  void on_frame(core::TrackerContext& ctx, const std::uint8_t* p, std::size_t n, std::int64_t arrival_ns);
  void request_model();
  // Sends what is due at `now` (connect, model request, keep-alive); returns when the next
  // one is due (steady ns).
  std::int64_t run_timers(std::int64_t now);
  void send_connect();
  void send_model_request();
  void malformed(core::TrackerContext& ctx, const char* what, const Result& r, std::size_t n);
  void apply_rigid_body_joints(const FrameOfData& f, core::Frame& out);

  Config config_;
  net::UdpSocket data_, command_;
  net::Endpoint data_local_, command_local_, server_;

  // Receive-loop state (the thread serving the sockets).
  bool version_known_ = false;
  Version version_{};
  bool model_wanted_ = true;
  std::int64_t next_connect_ns_ = 0, next_model_ns_ = 0, last_heard_ns_ = 0, next_keepalive_ns_ = 0;
  core::SequenceGaps sequence_;
  net::DatagramBatch batch_;  // receive buffers (kMaxPacketSize each), allocated here
  std::unique_ptr<FrameOfData> frame_;
  std::unique_ptr<ModelDef> model_, model_scratch_;
  std::array<SkeletonModel, kMaxSkeletons> models_{};
  std::size_t model_count_ = 0;
  struct ResolvedRigidBody {
    std::int32_t id;
    std::uint8_t joint;
  };
  std::array<ResolvedRigidBody, 64> rb_map_{};
  std::size_t rb_count_ = 0;
  std::int32_t rb_skeleton_id_ = -1;  // Motive skeleton the rigid bodies augment, -1 none

  // Status, read by info().
  std::atomic<bool> connected_{false}, model_received_{false};
  std::atomic<std::uint32_t> data_version_{0};  // major<<24 | minor<<16 | build<<8 | revision
  std::atomic<std::uint64_t> frames_before_version_{0}, model_requests_{0};
  std::atomic<std::uint64_t> unknown_skeleton_frames_{0};
  std::atomic<std::int64_t> last_frame_number_seen_{-1};
  std::atomic<std::uint64_t> sequence_restarts_{0}, foreign_replies_{0};
  std::atomic<std::uint32_t> skeletons_seen_{0}, rigid_bodies_seen_{0}, labeled_markers_seen_{0};
  core::SharedText server_text_;  // JSON: app, versions, connection info
  core::SharedText model_text_;   // JSON: names from the model definition
};

}  // namespace mh::trackers::natnet
