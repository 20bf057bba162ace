#include "trackers/natnet/natnet_tracker.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <cstring>

#include "core/decode_guard.hpp"
#include "core/registry.hpp"
#include "core/sanitize.hpp"
#include "core/time.hpp"
#include "trackers/natnet/natnet_encoder.hpp"

namespace mh::trackers::natnet {

using core::ParamSpec;
using core::ParamType;

namespace {
constexpr std::int64_t kRetryNs = 1'000'000'000;    // connect / model request retry
constexpr std::int64_t kSilenceNs = 2'000'000'000;  // server silent: ping again
// Datagrams per recvmmsg. receive_loop takes one batch per readable socket per pass and
// asks wait() (the timers) after each, so a flood on one socket starves neither the other
// socket nor the connect / model / keep-alive timers.
constexpr std::size_t kRecvBatch = 4;

std::uint32_t pack(Version v) {
  return (std::uint32_t{v.major} << 24) | (std::uint32_t{v.minor} << 16) | (std::uint32_t{v.build} << 8) | v.revision;
}
std::string version_string(Version v) { return fmt::format("{}.{}.{}.{}", v.major, v.minor, v.build, v.revision); }
}  // namespace

bool parse_version(std::string_view text, Version& out) {
  std::array<int, 4> parts{0, 0, 0, 0};
  std::size_t part = 0;
  const char* p = text.data();
  const char* end = text.data() + text.size();
  while (p < end && part < 4) {
    int v = -1;
    const auto r = std::from_chars(p, end, v);
    if (r.ec != std::errc() || v < 0 || v > 255) return false;
    parts[part++] = v;
    p = r.ptr;
    if (p < end) {
      if (*p != '.') return false;
      ++p;
      if (p == end) return false;
    }
  }
  if (p != end || part < 2) return false;
  out = {static_cast<std::uint8_t>(parts[0]), static_cast<std::uint8_t>(parts[1]), static_cast<std::uint8_t>(parts[2]),
         static_cast<std::uint8_t>(parts[3])};
  return is_supported(out);
}

std::vector<ParamSpec> param_specs() {
  return {
      {.key = "server_address", .type = ParamType::String, .default_value = "127.0.0.1",
       .description = "Address of the Motive (NatNet server) machine, for the command channel"},
      {.key = "command_port", .type = ParamType::Int, .default_value = 1510,
       .description = "Motive's command port (Streaming pane, Command Port)", .min = 1, .max = 65535},
      {.key = "connection", .type = ParamType::String, .default_value = "multicast",
       .description = "Transmission type set in Motive: \"multicast\" or \"unicast\"",
       .choices = {"multicast", "unicast"}},
      {.key = "multicast_group", .type = ParamType::String, .default_value = "239.255.42.99",
       .description = "Multicast group Motive streams to (Streaming pane, Multicast Interface)"},
      {.key = "data_port", .type = ParamType::Int, .default_value = 1511,
       .description = "Motive's data port (0 = any free port, for tests)", .min = 0, .max = 65535},
      {.key = "local_address", .type = ParamType::String, .default_value = "0.0.0.0",
       .description = "Local interface address to bind and join the group on (0.0.0.0 = any)"},
      {.key = "version", .type = ParamType::String, .default_value = "auto",
       .description = "NatNet data version: \"auto\" (from the server's reply) or a version such as \"3.1\" "
                      "to force one (2.0-4.x)"},
      {.key = "bone_coordinates", .type = ParamType::String, .default_value = "local",
       .description = "Skeleton bone coordinates set in Motive (\"Local Rigid Bodies\"/\"Skeleton Coordinates\"): "
                      "\"local\" (relative to the parent bone) or \"global\"",
       .choices = {"local", "global"}},
      {.key = "up_axis", .type = ParamType::String, .default_value = "y",
       .description = "Up axis set in Motive's streaming settings: \"y\" or \"z\"", .choices = {"y", "z"}},
      {.key = "rigid_bodies", .type = ParamType::StringMap, .default_value = nlohmann::json::object(),
       .description = "Rigid bodies standing in for joints: rigid body name or id -> hub joint name, "
                      "e.g. {\"HeadRig\" = \"HEAD\"}"},
      {.key = "rigid_body_skeleton", .type = ParamType::String, .default_value = "",
       .description = "Motive skeleton (name or id) whose joints the rigid bodies replace; empty = the rigid "
                      "bodies form their own skeleton"},
  };
}

Config parse_config(const core::Params& params) {
  Config c;
  c.server_address = params.get<std::string>("server_address");
  c.command_port = static_cast<std::uint16_t>(params.get<int>("command_port"));
  c.multicast = params.get<std::string>("connection") == "multicast";
  c.multicast_group = params.get<std::string>("multicast_group");
  c.data_port = static_cast<std::uint16_t>(params.get<int>("data_port"));
  c.local_address = params.get<std::string>("local_address");
  const auto version = params.get<std::string>("version");
  c.version_auto = version == "auto";
  if (!c.version_auto && !parse_version(version, c.version))
    throw core::ConfigError("version", "expected \"auto\" or a NatNet version 2.0-4.x such as \"3.1\", got \"" +
                                           version + "\"");
  c.bone_coordinates = params.get<std::string>("bone_coordinates") == "global" ? BoneCoordinates::Global
                                                                               : BoneCoordinates::Local;
  c.up_axis = params.get<std::string>("up_axis") == "z" ? UpAxis::Z : UpAxis::Y;
  for (const auto& [key, value] : params.json().at("rigid_bodies").items()) {
    const auto name = value.get<std::string>();
    const auto joint = core::joint_from_name(name);
    if (!joint)
      throw core::ConfigError("rigid_bodies", "rigid body \"" + key + "\": \"" + name +
                                                  "\" is not a joint name (HIPS, HEAD, HAND_L, ...)");
    if (key.empty()) throw core::ConfigError("rigid_bodies", "empty rigid body name");
    c.rigid_bodies.push_back({key, *joint});
  }
  if (c.rigid_bodies.size() > 64) throw core::ConfigError("rigid_bodies", "at most 64 rigid bodies");
  c.rigid_body_skeleton = params.get<std::string>("rigid_body_skeleton");
  return c;
}

NatNetTracker::NatNetTracker(Config config)
    : config_(std::move(config)),
      batch_(kMaxPacketSize, kRecvBatch),
      frame_(std::make_unique<FrameOfData>()),
      model_(std::make_unique<ModelDef>()),
      model_scratch_(std::make_unique<ModelDef>()) {
  if (!config_.version_auto) {
    version_known_ = true;
    version_ = config_.version;
    data_version_ = pack(version_);
  }
  try {
    server_ = net::resolve_host(config_.server_address, config_.command_port);
  } catch (const net::NetError& e) {
    throw core::ConfigError("server_address", e.what());
  }
  const bool any = config_.local_address.empty() || config_.local_address == "0.0.0.0";
  net::BindOptions data;
  data.port = config_.data_port;
  data.receive_buffer_bytes = 1 << 20;  // Motive bursts large frames; the default is small
  if (config_.multicast) {
    // Linux delivers group traffic only to sockets bound to the wildcard (or group) address.
    data.address = "0.0.0.0";
    data.multicast_group = config_.multicast_group;
    data.multicast_interface = any ? "" : config_.local_address;
  } else {
    data.address = any ? "0.0.0.0" : config_.local_address;
  }
  // Errors name the key at fault; a data port in use is retried by the hub.
  data_ = net::bind_tracker_socket(data, {.address = "local_address", .port = "data_port",
                                          .multicast_group = "multicast_group",
                                          .multicast_interface = "local_address"});
  net::BindOptions cmd;
  cmd.address = any ? "0.0.0.0" : config_.local_address;
  cmd.port = 0;
  command_ = net::bind_tracker_socket(cmd, {.address = "local_address", .port = "local_address"});
  data_local_ = data_.local_endpoint();
  command_local_ = command_.local_endpoint();
  // Numeric keys work before any model definition arrives.
  for (const auto& rb : config_.rigid_bodies) {
    std::int32_t id = 0;
    const auto r = std::from_chars(rb.key.data(), rb.key.data() + rb.key.size(), id);
    if (r.ec == std::errc() && r.ptr == rb.key.data() + rb.key.size() && rb_count_ < rb_map_.size())
      rb_map_[rb_count_++] = {id, static_cast<std::uint8_t>(core::index(rb.joint))};
  }
  std::int32_t sid = 0;
  const auto& s = config_.rigid_body_skeleton;
  if (!s.empty()) {
    const auto r = std::from_chars(s.data(), s.data() + s.size(), sid);
    if (r.ec == std::errc() && r.ptr == s.data() + s.size()) rb_skeleton_id_ = sid;
  }
  server_text_.set("{}");
  model_text_.set("{}");
}

NatNetTracker::~NatNetTracker() = default;

void NatNetTracker::send_connect() {
  std::uint8_t buf[kSenderSize + 16];
  ConnectRequest c;
  std::memcpy(c.app_name.data(), "MotionHub", 10);
  c.app_version = {0, 1, 0, 0};
  c.natnet_version = {4, 1, 0, 0};  // the newest layout this client decodes
  c.has_options = true;
  c.requested_bitstream = config_.version_auto ? Version{} : config_.version;
  const auto n = encode_connect(c, buf, sizeof(buf));
  (void)command_.send_to(buf, n, server_);
}

void NatNetTracker::send_model_request() {
  std::uint8_t buf[8];
  const auto n = encode_request_model_def(buf, sizeof(buf));
  (void)command_.send_to(buf, n, server_);
  model_requests_.fetch_add(1, std::memory_order_relaxed);
}

void NatNetTracker::request_model() {
  // run_timers() sends it at next_model_ns_, which is at least a retry interval after the
  // last request, so a stream of frames naming an unknown skeleton asks once a second.
  model_wanted_ = true;
}

std::int64_t NatNetTracker::run_timers(std::int64_t now) {
  const bool connected = connected_.load(std::memory_order_relaxed);
  // Connect until the server answers; ping again when it has gone quiet.
  const std::int64_t silent_at = last_heard_ns_ + kSilenceNs + 1;  // "silent": more than kSilenceNs
  if ((!connected || now >= silent_at) && now >= next_connect_ns_) {
    send_connect();
    next_connect_ns_ = now + kRetryNs;
  }
  if (model_wanted_ && version_known_ && now >= next_model_ns_) {
    send_model_request();
    next_model_ns_ = now + kRetryNs;
  }
  if (!config_.multicast && connected && now >= next_keepalive_ns_) {
    // Unicast servers drop clients that stop sending.
    std::uint8_t ka[8];
    (void)command_.send_to(ka, encode_keep_alive(ka, sizeof(ka)), server_);
    next_keepalive_ns_ = now + kRetryNs;
  }
  // When one of them is due next. A datagram can change what is due (a server info
  // connects, a frame wants the model); receive_loop asks wait() again after every batch.
  std::int64_t next = connected ? std::max(next_connect_ns_, silent_at) : next_connect_ns_;
  if (model_wanted_ && version_known_) next = std::min(next, next_model_ns_);
  if (!config_.multicast && connected) next = std::min(next, next_keepalive_ns_);
  return next;
}

void NatNetTracker::run(core::TrackerContext& ctx) {
  const std::int64_t start = core::now_ns();
  next_connect_ns_ = start;
  next_model_ns_ = start;
  next_keepalive_ns_ = start;
  last_heard_ns_ = start;
  sequence_.reset();
  model_wanted_ = true;
  run_timers(start);  // the first connect goes out now

  // Served by receive_loop on both sockets: from the hub's network loop (this thread
  // parks) or, without one, on this thread; the handler runs on one thread at a time.
  struct Handler {
    NatNetTracker& self;
    core::TrackerContext& ctx;
    // Runs what is due and waits until the next timer; a stop ends the wait at once.
    std::chrono::milliseconds wait() {
      const std::int64_t now = core::now_ns();
      const std::int64_t ns = self.run_timers(now) - now;
      return std::chrono::milliseconds(std::max<std::int64_t>(1, (ns + 999'999) / 1'000'000));
    }
    void on_idle() { self.run_timers(core::now_ns()); }
    void on_datagram(const net::Datagram& d) { self.handle(ctx, d); }
  } handler{*this, ctx};
  net::UdpSocket* sockets[2] = {&data_, &command_};
  net::receive_loop(ctx, std::span<net::UdpSocket* const>(sockets), batch_, handler);
}

void NatNetTracker::malformed(core::TrackerContext& ctx, const char* what, const Result& r, std::size_t n) {
  char why[200];
  const auto res = fmt::format_to_n(why, sizeof(why) - 1, "{}: {} in {} at body offset {} ({} bytes)", what,
                                    describe(r.error), r.section, r.offset, n);
  *res.out = '\0';
  ctx.report_malformed(why);
}

void NatNetTracker::handle(core::TrackerContext& ctx, const net::Datagram& d) {
  // Whatever a datagram makes the decode path throw (a JSON error, an allocation failure)
  // costs that datagram, counted as malformed; it never fails the tracker.
  try {
    dispatch(ctx, d);
  } catch (const std::exception& e) {
    core::report_decode_exception(ctx, d.size, d.from.ip, d.from.port, e);
  }
}

void NatNetTracker::dispatch(core::TrackerContext& ctx, const net::Datagram& d) {
  const std::uint8_t* p = d.data;
  const std::size_t n = d.size;
  const std::int64_t arrival_ns = d.arrival_ns;
  Header h;
  if (!read_header(p, n, h)) {
    ctx.report_malformed("datagram shorter than the NatNet header");
    return;
  }
  const auto id = static_cast<MessageId>(h.id);
  const bool reply = id == MessageId::ServerInfo || id == MessageId::ModelDef || id == MessageId::Response ||
                     id == MessageId::MessageString || id == MessageId::EchoResponse ||
                     id == MessageId::UnrecognizedRequest;
  if (reply && !(d.from == server_)) {
    // Command-channel replies count only from the server this tracker talks to: a server
    // info from anyone else (on either socket) would switch the decoder's version, a model
    // definition would replace the skeletons. Frames are taken from any sender (multicast
    // groups and unicast set-ups send them from ports the client cannot know).
    foreign_replies_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  switch (id) {
    case MessageId::ServerInfo:
      on_server_info(ctx, p, n);
      break;
    case MessageId::ModelDef:
      on_model_def(ctx, p, n);
      break;
    case MessageId::FrameOfData:
      on_frame(ctx, p, n, arrival_ns);
      break;
    case MessageId::Response:
    case MessageId::MessageString:
    case MessageId::EchoResponse:
    case MessageId::UnrecognizedRequest:
      last_heard_ns_ = arrival_ns;
      break;
    default: {
      char why[80];
      const auto res = fmt::format_to_n(why, sizeof(why) - 1, "unexpected NatNet message id {} ({} bytes)", h.id, n);
      *res.out = '\0';
      ctx.report_malformed(why);
    }
  }
}

void NatNetTracker::on_server_info(core::TrackerContext& ctx, const std::uint8_t* p, std::size_t n) {
  ServerInfo info;
  const auto r = decode_server_info(p, n, info);
  if (!r.ok()) return malformed(ctx, "server info", r, n);
  last_heard_ns_ = core::now_ns();
  if (config_.version_auto) {
    if (!is_supported(info.natnet_version)) {
      char why[120];
      const auto res = fmt::format_to_n(why, sizeof(why) - 1, "server streams NatNet {}, which this client cannot decode",
                                        version_string(info.natnet_version));
      *res.out = '\0';
      ctx.report_error(why);
      return;
    }
    // A new version invalidates the model layout we have: ask again.
    if (!version_known_ || !(version_ == info.natnet_version)) model_wanted_ = true;
    version_ = info.natnet_version;
    version_known_ = true;
    data_version_ = pack(version_);
  }
  next_model_ns_ = std::min(next_model_ns_, core::now_ns());
  if (!connected_.load(std::memory_order_relaxed)) {
    // Rare (once per connection), so the allocation here is off the per-frame path.
    nlohmann::json j = {{"app", std::string(info.app())},
                        {"app_version", version_string(info.app_version)},
                        {"natnet_version", version_string(info.natnet_version)}};
    if (info.has_connection_info) {
      j["data_port"] = info.data_port;
      j["multicast"] = info.multicast;
      const auto& g = info.multicast_group;
      j["multicast_group"] = fmt::format("{}.{}.{}.{}", g[0], g[1], g[2], g[3]);
      j["clock_frequency"] = info.clock_frequency;
    }
    server_text_.set(j.dump());
    connected_ = true;
  }
}

void NatNetTracker::on_model_def(core::TrackerContext& ctx, const std::uint8_t* p, std::size_t n) {
  if (!version_known_) return;  // cannot be decoded yet; it will be requested again
  const auto r = decode_model_def(p, n, version_, *model_scratch_);
  if (!r.ok()) return malformed(ctx, "model definition", r, n);
  last_heard_ns_ = core::now_ns();
  std::swap(model_, model_scratch_);
  const ModelDef& m = *model_;
  model_count_ = m.skeletons_stored();
  for (std::size_t i = 0; i < model_count_; ++i) build_model(m.skeletons[i], models_[i]);
  // Resolve rigid body names (numeric keys stay valid without a model).
  rb_count_ = 0;
  for (const auto& rb : config_.rigid_bodies) {
    std::int32_t id = 0;
    bool found = false;
    for (std::size_t i = 0; i < m.rigid_bodies_stored() && !found; ++i)
      if (view(m.rigid_bodies[i].name) == rb.key) id = m.rigid_bodies[i].id, found = true;
    if (!found) {
      const auto res = std::from_chars(rb.key.data(), rb.key.data() + rb.key.size(), id);
      found = res.ec == std::errc() && res.ptr == rb.key.data() + rb.key.size();
    }
    if (found && rb_count_ < rb_map_.size()) rb_map_[rb_count_++] = {id, static_cast<std::uint8_t>(core::index(rb.joint))};
  }
  if (!config_.rigid_body_skeleton.empty())
    for (std::size_t i = 0; i < model_count_; ++i)
      if (view(m.skeletons[i].name) == config_.rigid_body_skeleton) rb_skeleton_id_ = m.skeletons[i].id;

  nlohmann::json j = {{"skeletons", nlohmann::json::array()},
                      {"rigid_bodies", nlohmann::json::array()},
                      {"marker_sets", nlohmann::json::array()},
                      {"complete", m.complete}};
  for (std::size_t i = 0; i < model_count_; ++i)
    j["skeletons"].push_back({{"name", std::string(view(models_[i].name))},
                              {"id", models_[i].id},
                              {"bones", models_[i].bone_count},
                              {"mapped_joints", models_[i].mapped_joints}});
  for (std::size_t i = 0; i < m.rigid_bodies_stored(); ++i)
    j["rigid_bodies"].push_back({{"name", std::string(view(m.rigid_bodies[i].name))}, {"id", m.rigid_bodies[i].id}});
  for (std::size_t i = 0; i < m.marker_sets_stored(); ++i) j["marker_sets"].push_back(std::string(view(m.marker_sets[i].name)));
  model_text_.set(j.dump());
  model_wanted_ = false;
  model_received_ = true;
}

void NatNetTracker::on_frame(core::TrackerContext& ctx, const std::uint8_t* p, std::size_t n, std::int64_t arrival_ns) {
  if (!version_known_) {
    frames_before_version_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  FrameOfData& f = *frame_;
  const auto r = decode_frame(p, n, version_, f);
  if (!r.ok()) return malformed(ctx, "frame", r, n);
  last_heard_ns_ = arrival_ns;

  const auto number = static_cast<std::uint32_t>(f.frame_number);
  if (const std::uint32_t lost = sequence_.update(number, arrival_ns))
    ctx.stats().gaps.fetch_add(lost, std::memory_order_relaxed);
  sequence_restarts_.store(sequence_.restarts(), std::memory_order_relaxed);
  last_frame_number_seen_.store(f.frame_number, std::memory_order_relaxed);
  skeletons_seen_.store(static_cast<std::uint32_t>(f.skeleton_count), std::memory_order_relaxed);
  rigid_bodies_seen_.store(static_cast<std::uint32_t>(f.rigid_body_count), std::memory_order_relaxed);
  labeled_markers_seen_.store(static_cast<std::uint32_t>(f.labeled_marker_count), std::memory_order_relaxed);
  if (f.models_changed()) request_model();

  core::Frame* out = ctx.begin_frame();
  if (!out) return;  // hub behind; counted as dropped
  out->sequence = number;
  out->receive_time_ns = arrival_ns;
  out->source_time_ns = version_.at_least(2, 6) && std::isfinite(f.timestamp) && f.timestamp >= 0 && f.timestamp < 9e9
                            ? static_cast<std::int64_t>(f.timestamp * 1e9)
                            : core::kNoTime;
  bool unknown = false;
  for (std::size_t i = 0; i < f.skeletons_stored(); ++i) {
    const SkeletonData& sd = f.skeletons[i];
    const SkeletonModel* model = nullptr;
    for (std::size_t k = 0; k < model_count_ && !model; ++k)
      if (models_[k].id == sd.id) model = &models_[k];
    if (!model) {
      unknown = true;
      continue;
    }
    core::Skeleton* s = out->add_skeleton();
    if (!s) break;
    s->source_id = static_cast<std::uint32_t>(sd.id);
    to_hub(*model, sd, config_.bone_coordinates, config_.up_axis, *s);
  }
  if (unknown) {
    unknown_skeleton_frames_.fetch_add(1, std::memory_order_relaxed);
    request_model();
  }
  if (rb_count_ > 0) apply_rigid_body_joints(f, *out);
  // The decoder checked every value; the local-to-world chain can still add up offsets
  // beyond the position bound. A frame with such a skeleton is not published.
  for (std::size_t i = 0; i < out->skeleton_count; ++i) {
    int joint = -1;
    if (const auto e = core::check_skeleton(out->skeletons[i], joint); e != core::ValueError::None) {
      char why[160];
      const auto res = fmt::format_to_n(why, sizeof(why) - 1, "frame {}: skeleton {} joint {}: {}", number,
                                        out->skeletons[i].source_id, core::kJoints[joint].name, core::describe(e));
      *res.out = '\0';
      ctx.report_malformed(why);
      return;  // the frame from begin_frame() is reused, never published
    }
  }
  ctx.publish();
}

void NatNetTracker::apply_rigid_body_joints(const FrameOfData& f, core::Frame& out) {
  core::Skeleton* target = nullptr;
  if (rb_skeleton_id_ >= 0)
    for (std::size_t i = 0; i < out.skeleton_count && !target; ++i)
      if (out.skeletons[i].source_id == static_cast<std::uint32_t>(rb_skeleton_id_)) target = &out.skeletons[i];
  for (std::size_t i = 0; i < f.rigid_bodies_stored(); ++i) {
    const RigidBodyData& rb = f.rigid_bodies[i];
    for (std::size_t k = 0; k < rb_count_; ++k) {
      if (rb_map_[k].id != rb.id) continue;
      if (!target) {
        target = out.add_skeleton();
        if (!target) return;
        target->source_id = kRigidBodySkeletonId;
      }
      core::JointPose& jp = target->joints[rb_map_[k].joint];
      jp.position = to_hub(rb.position, config_.up_axis);
      jp.rotation = to_hub(rb.rotation, config_.up_axis);
      jp.confidence = rb.tracking_valid ? core::Confidence::High : core::Confidence::None;
    }
  }
}

nlohmann::json NatNetTracker::info() const {
  const std::uint32_t v = data_version_.load(std::memory_order_relaxed);
  nlohmann::json j = {
      {"server", server_.to_string()},
      {"connection", config_.multicast ? "multicast" : "unicast"},
      {"data_bound", data_local_.to_string()},
      {"data_port", data_local_.port},
      {"command_bound", command_local_.to_string()},
      {"connected", connected_.load(std::memory_order_relaxed)},
      {"model_received", model_received_.load(std::memory_order_relaxed)},
      {"data_version", v ? fmt::format("{}.{}.{}.{}", v >> 24, (v >> 16) & 0xff, (v >> 8) & 0xff, v & 0xff)
                         : std::string("unknown")},
      {"version_forced", !config_.version_auto},
      {"bone_coordinates", config_.bone_coordinates == BoneCoordinates::Local ? "local" : "global"},
      {"up_axis", config_.up_axis == UpAxis::Y ? "y" : "z"},
      {"datagrams", batch_.datagrams()},
      {"frames_before_version", frames_before_version_.load(std::memory_order_relaxed)},
      {"model_requests", model_requests_.load(std::memory_order_relaxed)},
      {"unknown_skeleton_frames", unknown_skeleton_frames_.load(std::memory_order_relaxed)},
      {"last_frame_number", last_frame_number_seen_.load(std::memory_order_relaxed)},
      {"sequence_restarts", sequence_restarts_.load(std::memory_order_relaxed)},
      {"foreign_replies", foreign_replies_.load(std::memory_order_relaxed)},
      {"skeletons_seen", skeletons_seen_.load(std::memory_order_relaxed)},
      {"rigid_bodies_seen", rigid_bodies_seen_.load(std::memory_order_relaxed)},
      {"labeled_markers_seen", labeled_markers_seen_.load(std::memory_order_relaxed)},
  };
  if (config_.multicast) j["multicast_group"] = config_.multicast_group;
  j["server_info"] = nlohmann::json::parse(server_text_.get(), nullptr, false);
  j["model"] = nlohmann::json::parse(model_text_.get(), nullptr, false);
  return j;
}

}  // namespace mh::trackers::natnet

void mh_register_tracker_natnet(mh::core::Registry& r) {
  using namespace mh::trackers::natnet;
  r.trackers.add(mh::core::TrackerType{
      .id = "natnet",
      .name = "OptiTrack Motive (NatNet)",
      .description = "Receives Motive's NatNet 2.x-4.x stream directly (no SDK): skeletons mapped to the 21 joints, "
                     "rigid bodies as joints; multicast or unicast, command channel for version and model definitions",
      .params = param_specs(),
      .create = [](const mh::core::Params& p, const mh::core::FactoryEnv&) -> std::unique_ptr<mh::core::Tracker> {
        return std::make_unique<NatNetTracker>(parse_config(p));
      },
      // Optical markers: millimetre positions, rigid-body hands best of all.
      .accuracy = mh::core::AccuracyProfile::uniform(10.0f, 4.0f).set_position(
          {mh::core::Joint::HandL, mh::core::Joint::HandR}, 20.0f),
  });
}
