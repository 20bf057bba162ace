#include "trackers/natnet/natnet_protocol.hpp"

#include <bit>
#include <cmath>
#include <cstring>
#include <span>

#include "core/sanitize.hpp"
#include "net/byte_reader.hpp"

namespace mh::trackers::natnet {

std::string_view describe(Error e) {
  switch (e) {
    case Error::None: return "ok";
    case Error::Truncated: return "truncated datagram";
    case Error::LengthMismatch: return "datagram longer than its byte count";
    case Error::UnexpectedMessage: return "unexpected message id";
    case Error::UnsupportedVersion: return "unsupported NatNet version";
    case Error::Overrun: return "field runs past the end of the body";
    case Error::BadCount: return "count larger than the remaining bytes";
    case Error::BadString: return "unterminated string";
    case Error::SectionSize: return "section larger than its byte size";
    case Error::TrailingBytes: return "bytes after the last field";
    case Error::NotFinite: return "NaN or infinite value";
    case Error::OutOfRange: return "position beyond 10 km";
    case Error::NotUnitQuaternion: return "rotation is not a unit quaternion";
  }
  return "unknown error";
}

bool read_header(const std::uint8_t* data, std::size_t size, Header& out) {
  if (size < kHeaderSize) return false;
  net::ByteReader r(data, kHeaderSize);
  return r.le(out.id) && r.le(out.body_size);
}

void set_name(Name& n, std::string_view s) {
  const std::size_t k = std::min(s.size(), n.size() - 1);
  std::memcpy(n.data(), s.data(), k);
  n[k] = '\0';
}

const SkeletonDescription* ModelDef::find_skeleton(std::int32_t id) const {
  for (std::size_t i = 0; i < skeletons_stored(); ++i)
    if (skeletons[i].id == id) return &skeletons[i];
  return nullptr;
}

namespace {

// A cursor over one message body: net::ByteReader plus why and where the first failure
// happened, and the value checks. The first failure sticks (every ByteReader failure passes
// through ok(), so the reader has failed exactly when err_ is set): later reads fail too,
// so a decoder can read a run of fields and check once.
class Reader {
 public:
  Reader(const std::uint8_t* p, std::size_t n) : r_(p, n) {}

  bool failed() const { return err_ != Error::None; }
  std::size_t offset() const { return r_.offset(); }
  std::size_t remaining() const { return r_.remaining(); }
  void section(std::string_view s) {
    if (!failed()) section_ = s;  // keep the section where the first failure happened
  }
  Result result() const { return {err_, r_.offset(), section_}; }
  bool fail(Error e) {
    if (err_ == Error::None) err_ = e;
    return r_.fail();
  }

  bool need(std::size_t k) { return ok(r_.need(k)); }
  bool skip(std::size_t k) { return ok(r_.skip(k)); }
  bool u8(std::uint8_t& v) { return ok(r_.u8(v)); }
  bool u16(std::uint16_t& v) { return ok(r_.le(v)); }
  bool u32(std::uint32_t& v) { return ok(r_.le(v)); }
  bool i32(std::int32_t& v) { return ok(r_.le(v)); }
  bool f32(float& v) { return ok(r_.le(v)); }
  // 64-bit fields are read as two 32-bit halves, as this decoder always has: a body that
  // ends between them reports the offset after the low half.
  bool u64(std::uint64_t& v) {
    std::uint32_t lo = 0, hi = 0;
    if (!u32(lo) || !u32(hi)) return false;
    v = (std::uint64_t{hi} << 32) | lo;
    return true;
  }
  bool f64(double& v) {
    std::uint64_t u = 0;
    if (!u64(u)) return false;
    v = std::bit_cast<double>(u);
    return true;
  }
  bool vec3(Vec3& v) { return f32(v.x) && f32(v.y) && f32(v.z); }
  bool quat(Quat& q) { return f32(q.x) && f32(q.y) && f32(q.z) && f32(q.w); }
  bool bytes(std::size_t k, std::span<const std::uint8_t>& out) { return ok(r_.bytes(k, out)); }

  // A NUL-terminated string inside the body.
  bool str(std::string_view& s) { return ok(r_.cstr(s), Error::BadString); }
  bool name(Name& n) {
    std::string_view s;
    if (!str(s)) return false;
    core::to_utf8(s, n.data(), n.size());
    return true;
  }
  // Value checks: a bad value fails the read like a short buffer does.
  bool check(core::ValueError e) { return e == core::ValueError::None ? !failed() : fail(core::as_error<Error>(e)); }
  bool position(Vec3& v) { return vec3(v) && check(core::check_position(v.x, v.y, v.z)); }
  bool rotation(Quat& q) { return quat(q) && check(core::check_rotation(q.x, q.y, q.z, q.w)); }
  bool finite(float& v) { return f32(v) && check(std::isfinite(v) ? core::ValueError::None : core::ValueError::NotFinite); }
  // A count of items of at least `min_item` bytes each: negative or more than the rest of the
  // body can hold is an error, so no loop over a hostile count ever starts.
  bool count(std::int32_t& c, std::size_t min_item) {
    if (!i32(c)) return false;
    if (c < 0 || static_cast<std::size_t>(c) > remaining() / (min_item ? min_item : 1)) return fail(Error::BadCount);
    return true;
  }

  // 4.1+ sections and descriptions announce their byte size; a known layout that reads past
  // it is an error, and bytes it does not use (a newer minor version's additions) are skipped.
  bool begin_sized(std::size_t& end) {
    std::int32_t size = 0;
    if (!i32(size)) return false;
    if (size < 0 || static_cast<std::size_t>(size) > remaining()) return fail(Error::BadCount);
    end = offset() + static_cast<std::size_t>(size);
    return true;
  }
  bool end_sized(std::size_t end) {
    if (failed()) return false;
    if (offset() > end) return fail(Error::SectionSize);
    return ok(r_.seek(end));
  }

 private:
  // A ByteReader result: a failed read fails the decoder with `why` (unless it already had).
  bool ok(bool read, Error why = Error::Overrun) { return read || fail(why); }

  net::ByteReader r_;
  Error err_ = Error::None;
  std::string_view section_ = "";
};

// Checks the header of a datagram and returns a reader over its body.
bool open_body(const std::uint8_t* data, std::size_t size, MessageId expected, Result& res, const std::uint8_t*& body,
               std::size_t& body_size) {
  Header h;
  if (!read_header(data, size, h)) {
    res = {Error::Truncated, 0, "header"};
    return false;
  }
  if (h.id != static_cast<std::uint16_t>(expected)) {
    res = {Error::UnexpectedMessage, 0, "header"};
    return false;
  }
  if (size - kHeaderSize < h.body_size) {
    res = {Error::Truncated, size - kHeaderSize, "header"};
    return false;
  }
  if (size - kHeaderSize > h.body_size) {
    res = {Error::LengthMismatch, h.body_size, "header"};
    return false;
  }
  body = data + kHeaderSize;
  body_size = h.body_size;
  return true;
}

std::size_t rigid_body_min_size(Version v) {
  std::size_t n = 4 + 12 + 16 + 4;  // id, position, rotation, mean error
  if (v.major < 3) n += 4;          // marker count
  if (v.at_least(2, 6)) n += 2;     // params
  return n;
}

bool read_rigid_body(Reader& r, Version v, RigidBodyData& rb) {
  r.i32(rb.id);
  r.position(rb.position);
  r.quat(rb.rotation);  // checked below, once the tracking flag is known
  rb.marker_count = 0;
  if (v.major < 3) {
    // 2.x repeats the body's markers in every frame: positions, ids, sizes.
    r.count(rb.marker_count, 12 + 4 + 4);
    r.skip(static_cast<std::size_t>(rb.marker_count) * 20);
  }
  r.finite(rb.mean_error);
  rb.params = 0;
  rb.tracking_valid = true;
  if (v.at_least(2, 6)) {
    r.u16(rb.params);
    rb.tracking_valid = (rb.params & 0x01) != 0;
  }
  if (r.failed()) return false;
  Quat& q = rb.rotation;
  // An all-zero rotation on a body flagged untracked is "no data", not garbage: identity
  // (its joint gets confidence NONE). Anywhere else it is refused like any non-unit one.
  if (!rb.tracking_valid && q.x == 0 && q.y == 0 && q.z == 0 && q.w == 0) {
    q = Quat{};
    return true;
  }
  return r.check(core::check_rotation(q.x, q.y, q.z, q.w));
}

bool read_channels(Reader& r, ChannelDeviceData& d) {
  r.i32(d.id);
  r.count(d.channel_count, 4);
  for (std::int32_t c = 0; c < d.channel_count && !r.failed(); ++c) {
    std::int32_t frames = 0;
    r.count(frames, 4);
    r.skip(static_cast<std::size_t>(frames) * 4);
  }
  return !r.failed();
}

// The "count [, size]" opening of a 4.1+ sized frame section.
bool open_section(Reader& r, Version v, std::string_view name, std::int32_t& count, std::size_t min_item,
                  std::size_t& end) {
  r.section(name);
  r.count(count, min_item);
  end = SIZE_MAX;
  if (v.at_least(4, 1)) r.begin_sized(end);
  return !r.failed();
}
bool close_section(Reader& r, std::size_t end) { return end == SIZE_MAX ? !r.failed() : r.end_sized(end); }

}  // namespace

Result decode_frame(const std::uint8_t* data, std::size_t size, Version v, FrameOfData& out) {
  Result res;
  const std::uint8_t* body = nullptr;
  std::size_t body_size = 0;
  if (!open_body(data, size, MessageId::FrameOfData, res, body, body_size)) return res;
  if (!is_supported(v)) return {Error::UnsupportedVersion, 0, "version"};
  Reader r(body, body_size);
  std::size_t end = 0;

  r.section("frame number");
  r.i32(out.frame_number);

  if (open_section(r, v, "marker sets", out.marker_set_count, 1 + 4, end)) {
    for (std::int32_t i = 0; i < out.marker_set_count && !r.failed(); ++i) {
      std::string_view name;
      std::int32_t markers = 0;
      r.str(name);
      r.count(markers, 12);
      r.skip(static_cast<std::size_t>(markers) * 12);
      if (static_cast<std::size_t>(i) < kMaxMarkerSets) out.marker_sets[i] = {name, markers};
    }
  }
  close_section(r, end);

  if (open_section(r, v, "unlabeled markers", out.unlabeled_marker_count, 12, end))
    r.skip(static_cast<std::size_t>(out.unlabeled_marker_count) * 12);
  close_section(r, end);

  if (open_section(r, v, "rigid bodies", out.rigid_body_count, rigid_body_min_size(v), end)) {
    RigidBodyData scratch;
    for (std::int32_t i = 0; i < out.rigid_body_count && !r.failed(); ++i)
      read_rigid_body(r, v, static_cast<std::size_t>(i) < kMaxRigidBodies ? out.rigid_bodies[i] : scratch);
  }
  close_section(r, end);

  out.skeleton_count = 0;
  if (v.at_least(2, 1)) {
    if (open_section(r, v, "skeletons", out.skeleton_count, 8, end)) {
      RigidBodyData scratch;
      for (std::int32_t i = 0; i < out.skeleton_count && !r.failed(); ++i) {
        std::int32_t id = 0, bones = 0;
        r.i32(id);
        r.count(bones, rigid_body_min_size(v));
        SkeletonData* s = static_cast<std::size_t>(i) < kMaxSkeletons ? &out.skeletons[i] : nullptr;
        if (s) {
          s->id = id;
          s->bone_count = bones;
        }
        for (std::int32_t b = 0; b < bones && !r.failed(); ++b)
          read_rigid_body(r, v, s && static_cast<std::size_t>(b) < kMaxBones ? s->bones[b] : scratch);
      }
    }
    close_section(r, end);
  }

  out.asset_count = 0;
  if (v.at_least(4, 1)) {
    if (open_section(r, v, "assets", out.asset_count, 12, end)) {
      for (std::int32_t i = 0; i < out.asset_count && !r.failed(); ++i) {
        std::int32_t id = 0, bodies = 0, markers = 0;
        r.i32(id);
        r.count(bodies, 38);  // id, position, rotation, mean error, params
        r.skip(static_cast<std::size_t>(bodies) * 38);
        r.count(markers, 26);  // id, position, size, params, residual
        r.skip(static_cast<std::size_t>(markers) * 26);
      }
    }
    close_section(r, end);
  }

  out.labeled_marker_count = 0;
  if (v.at_least(2, 3)) {
    const bool params = v.at_least(2, 6), residual = v.major >= 3;
    const std::size_t item = 4 + 12 + 4 + (params ? 2 : 0) + (residual ? 4 : 0);
    if (open_section(r, v, "labeled markers", out.labeled_marker_count, item, end)) {
      LabeledMarker scratch;
      for (std::int32_t i = 0; i < out.labeled_marker_count && !r.failed(); ++i) {
        LabeledMarker& m = static_cast<std::size_t>(i) < kMaxMarkers ? out.labeled_markers[i] : scratch;
        r.i32(m.id);
        r.position(m.position);
        r.finite(m.size);
        m.params = 0;
        m.residual = 0;
        if (params) r.u16(m.params);
        if (residual) r.finite(m.residual);
      }
    }
    close_section(r, end);
  }

  out.force_plate_count = 0;
  if (v.at_least(2, 9)) {
    if (open_section(r, v, "force plates", out.force_plate_count, 8, end)) {
      ChannelDeviceData scratch;
      for (std::int32_t i = 0; i < out.force_plate_count && !r.failed(); ++i)
        read_channels(r, static_cast<std::size_t>(i) < kMaxForcePlates ? out.force_plates[i] : scratch);
    }
    close_section(r, end);
  }

  out.device_count = 0;
  if (v.at_least(2, 11)) {
    if (open_section(r, v, "devices", out.device_count, 8, end)) {
      ChannelDeviceData scratch;
      for (std::int32_t i = 0; i < out.device_count && !r.failed(); ++i)
        read_channels(r, static_cast<std::size_t>(i) < kMaxDevices ? out.devices[i] : scratch);
    }
    close_section(r, end);
  }

  r.section("frame suffix");
  out.latency = 0;
  if (v.major < 3) r.finite(out.latency);  // 3.0 replaced it with the camera stamps below
  r.u32(out.timecode);
  r.u32(out.timecode_sub);
  out.timestamp = 0;
  if (v.at_least(2, 7)) {
    r.f64(out.timestamp);
  } else if (v.at_least(2, 6)) {
    float t = 0;
    r.f32(t);
    out.timestamp = t;
  }
  r.check(std::isfinite(out.timestamp) ? core::ValueError::None : core::ValueError::NotFinite);
  out.camera_mid_exposure = out.camera_data_received = out.transmit = 0;
  if (v.major >= 3) {
    r.u64(out.camera_mid_exposure);
    r.u64(out.camera_data_received);
    r.u64(out.transmit);
  }
  out.precision_seconds = out.precision_fraction = 0;
  if (v.at_least(4, 1)) {
    r.u32(out.precision_seconds);
    r.u32(out.precision_fraction);
  }
  out.params = 0;
  if (v.at_least(2, 6)) r.u16(out.params);
  // Servers end the body with a zero int32 ("end of data" tag).
  if (!r.failed() && r.remaining() == 4) r.skip(4);
  if (!r.failed() && r.remaining() != 0) r.fail(Error::TrailingBytes);
  return r.result();
}

namespace {

std::size_t rigid_body_description_min_size(Version v) {
  return 1 + 4 + 4 + 12 + (v.major >= 3 ? 4 : 0);  // name, id, parent, offset, marker count
}

bool read_rigid_body_description(Reader& r, Version v, RigidBodyDescription& d) {
  r.name(d.name);
  r.i32(d.id);
  r.i32(d.parent_id);
  r.position(d.offset);
  d.marker_count = 0;
  if (v.major >= 3) {
    r.count(d.marker_count, 12 + 4 + (v.major >= 4 ? 1 : 0));
    r.skip(static_cast<std::size_t>(d.marker_count) * 16);  // positions, required labels
    if (v.major >= 4) {
      std::string_view marker_name;
      for (std::int32_t i = 0; i < d.marker_count && r.str(marker_name); ++i) {
      }
    }
  }
  return !r.failed();
}

bool skip_strings(Reader& r, std::int32_t n) {
  std::string_view s;
  for (std::int32_t i = 0; i < n && r.str(s); ++i) {
  }
  return !r.failed();
}

}  // namespace

Result decode_model_def(const std::uint8_t* data, std::size_t size, Version v, ModelDef& out) {
  Result res;
  const std::uint8_t* body = nullptr;
  std::size_t body_size = 0;
  if (!open_body(data, size, MessageId::ModelDef, res, body, body_size)) return res;
  if (!is_supported(v)) return {Error::UnsupportedVersion, 0, "version"};
  Reader r(body, body_size);
  out.marker_set_count = out.rigid_body_count = out.skeleton_count = 0;
  out.force_plate_count = out.device_count = out.camera_count = out.asset_count = out.other_count = 0;
  out.complete = true;

  r.section("description count");
  r.count(out.description_count, 4 + 1);
  const bool sized = v.at_least(4, 1);
  for (std::int32_t i = 0; i < out.description_count && !r.failed(); ++i) {
    std::int32_t type = 0;
    r.section("description type");
    r.i32(type);
    std::size_t end = SIZE_MAX;
    if (sized) r.begin_sized(end);
    if (r.failed()) break;
    switch (static_cast<DescriptionType>(type)) {
      case DescriptionType::MarkerSet: {
        r.section("marker set description");
        MarkerSetDescription scratch;
        MarkerSetDescription& d = out.marker_set_count < kMaxMarkerSets ? out.marker_sets[out.marker_set_count] : scratch;
        r.name(d.name);
        r.count(d.marker_count, 1);
        skip_strings(r, d.marker_count);
        if (out.marker_set_count < UINT16_MAX) ++out.marker_set_count;
        break;
      }
      case DescriptionType::RigidBody: {
        r.section("rigid body description");
        RigidBodyDescription scratch;
        read_rigid_body_description(r, v,
                                    out.rigid_body_count < kMaxRigidBodies ? out.rigid_bodies[out.rigid_body_count] : scratch);
        if (out.rigid_body_count < UINT16_MAX) ++out.rigid_body_count;
        break;
      }
      case DescriptionType::Skeleton: {
        r.section("skeleton description");
        SkeletonDescription* s = out.skeleton_count < kMaxSkeletons ? &out.skeletons[out.skeleton_count] : nullptr;
        Name name{};
        std::int32_t id = 0, bones = 0;
        r.name(name);
        r.i32(id);
        r.count(bones, rigid_body_description_min_size(v));
        if (s) {
          s->name = name;
          s->id = id;
          s->bone_count = bones;
        }
        RigidBodyDescription scratch;
        for (std::int32_t b = 0; b < bones && !r.failed(); ++b)
          read_rigid_body_description(r, v, s && static_cast<std::size_t>(b) < kMaxBones ? s->bones[b] : scratch);
        if (out.skeleton_count < UINT16_MAX) ++out.skeleton_count;
        break;
      }
      case DescriptionType::ForcePlate: {
        r.section("force plate description");
        std::int32_t id = 0, channels = 0;
        std::string_view serial;
        r.i32(id);
        r.str(serial);
        r.skip(4 + 4 + 12 + 12 * 12 * 4 + 4 * 3 * 4);  // width, length, origin, calibration, corners
        if (v.major >= 3) {
          r.skip(4 + 4);  // plate type, channel data type
          r.count(channels, 1);
          skip_strings(r, channels);
        }
        ++out.force_plate_count;
        break;
      }
      case DescriptionType::Device: {
        r.section("device description");
        std::int32_t id = 0, channels = 0;
        std::string_view s;
        r.i32(id);
        r.str(s);       // name
        r.str(s);       // serial number
        r.skip(4 + 4);  // device type, channel data type
        r.count(channels, 1);
        skip_strings(r, channels);
        ++out.device_count;
        break;
      }
      case DescriptionType::Camera: {
        r.section("camera description");
        std::string_view s;
        r.str(s);
        r.skip(12 + 16);  // position, orientation
        ++out.camera_count;
        break;
      }
      case DescriptionType::Asset: {
        r.section("asset description");
        std::string_view s;
        std::int32_t bodies = 0, markers = 0;
        r.str(s);
        r.skip(4 + 4);  // asset type, id
        r.count(bodies, rigid_body_description_min_size(v));
        RigidBodyDescription scratch;
        for (std::int32_t b = 0; b < bodies && !r.failed(); ++b) read_rigid_body_description(r, v, scratch);
        r.count(markers, 1 + 4 + 12 + 4 + 2);
        for (std::int32_t m = 0; m < markers && !r.failed(); ++m) {
          r.str(s);
          r.skip(4 + 12 + 4 + 2);  // id, position, size, params
        }
        ++out.asset_count;
        break;
      }
      default:
        if (!sized) {
          // No size to skip it by: keep what came before.
          out.complete = false;
          return r.result();
        }
        ++out.other_count;
        break;
    }
    if (sized) r.end_sized(end);
  }
  if (!r.failed() && r.remaining() != 0) r.fail(Error::TrailingBytes);
  return r.result();
}

namespace {
bool read_sender(Reader& r, std::array<char, kSenderNameSize + 1>& name, Version& app, Version& natnet) {
  if (!r.need(kSenderSize)) return false;
  // A fixed 256-byte field: the name ends at the first NUL (what follows is uninitialised).
  std::span<const std::uint8_t> raw;
  r.bytes(kSenderNameSize, raw);
  std::string_view field(reinterpret_cast<const char*>(raw.data()), raw.size());
  const auto nul = field.find('\0');
  if (nul != std::string_view::npos) field = field.substr(0, nul);
  core::to_utf8(field, name.data(), name.size());
  r.u8(app.major), r.u8(app.minor), r.u8(app.build), r.u8(app.revision);
  r.u8(natnet.major), r.u8(natnet.minor), r.u8(natnet.build), r.u8(natnet.revision);
  return !r.failed();
}
}  // namespace

Result decode_server_info(const std::uint8_t* data, std::size_t size, ServerInfo& out) {
  Result res;
  const std::uint8_t* body = nullptr;
  std::size_t body_size = 0;
  if (!open_body(data, size, MessageId::ServerInfo, res, body, body_size)) return res;
  Reader r(body, body_size);
  r.section("sender");
  out = ServerInfo{};
  if (!read_sender(r, out.app_name, out.app_version, out.natnet_version)) return r.result();
  // 3.0+ servers add their connection details; newer ones may add more after them.
  if (r.remaining() >= 8 + 2 + 1 + 4) {
    r.section("connection info");
    std::uint8_t multicast = 0;
    r.u64(out.clock_frequency);
    r.u16(out.data_port);
    r.u8(multicast);
    for (auto& b : out.multicast_group) r.u8(b);
    out.multicast = multicast != 0;
    out.has_connection_info = true;
  }
  return r.result();
}

Result decode_connect(const std::uint8_t* data, std::size_t size, ConnectRequest& out) {
  Result res;
  const std::uint8_t* body = nullptr;
  std::size_t body_size = 0;
  if (!open_body(data, size, MessageId::Connect, res, body, body_size)) return res;
  Reader r(body, body_size);
  r.section("sender");
  out = ConnectRequest{};
  if (!read_sender(r, out.app_name, out.app_version, out.natnet_version)) return r.result();
  if (r.remaining() >= 5) {
    std::uint8_t subscribed = 0;
    r.u8(subscribed);
    Version& b = out.requested_bitstream;
    r.u8(b.major), r.u8(b.minor), r.u8(b.build), r.u8(b.revision);
    out.has_options = true;
  }
  return r.result();
}

}  // namespace mh::trackers::natnet
