#include "record/take_reader.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "core/time.hpp"
#include "record/sqlite.hpp"

namespace mh::record {

namespace {

sql::Db open_take_db(const std::string& path) {
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw TakeError(path + ": cannot open (no such file or no permission)");
    char head[16] = {};
    in.read(head, sizeof head);
    if (in.gcount() < 16 || std::string_view(head, 15) != "SQLite format 3")
      throw TakeError(path + ": not a MotionHub take (not an SQLite database)");
  }
  try {
    // Read-write when allowed: SQLite then replays a WAL left behind by a crash.
    const int flags = ::access(path.c_str(), W_OK) == 0 ? SQLITE_OPEN_READWRITE : SQLITE_OPEN_READONLY;
    sql::Db db(path, flags);
    const auto app = db.query_int("PRAGMA application_id");
    if (app != kApplicationId) throw TakeError(path + ": an SQLite database, but not a MotionHub take (application_id)");
    const auto version = db.query_int("PRAGMA user_version");
    if (version > kFormatVersion)
      throw TakeError(path + ": take format version " + std::to_string(version) + " is newer than this MotionHub (" +
                      std::to_string(kFormatVersion) + ")");
    return db;
  } catch (const sql::SqliteError& e) {
    throw TakeError(path + ": " + e.what());
  }
}

// Seconds from `start` to `t` (recorded nanoseconds). In double when the int64 difference
// would overflow: a corrupted take can hold any values there.
double seconds_between(std::int64_t start, std::int64_t t) {
  std::int64_t d = 0;
  if (__builtin_sub_overflow(t, start, &d)) return (static_cast<double>(t) - static_cast<double>(start)) * 1e-9;
  return static_cast<double>(d) * 1e-9;
}

// start + seconds, saturated at the int64 range (the bounds of a time range query).
std::int64_t add_seconds(std::int64_t start, double seconds) {
  const double ns = seconds * 1e9;
  if (!(ns < 9.2e18)) return INT64_MAX;
  std::int64_t r = 0;
  if (__builtin_add_overflow(start, static_cast<std::int64_t>(ns), &r)) return INT64_MAX;
  return r;
}

nlohmann::json parse_json(const std::string& s) {
  auto j = nlohmann::json::parse(s, nullptr, false);
  return j.is_discarded() ? nlohmann::json::object() : j;
}

}  // namespace

std::string TakeInfo::recovery_note() const {
  if (clean_close) return "";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3f s", last_frame_s);
  std::string note = !error.empty() ? "stopped by an error (" + error + "), last frame at " + buf
                                    : std::string("recovered after an unclean stop, last frame at ") + buf;
  // The wall time of the last frame; left out when a corrupted take puts it beyond int64 ns.
  const double last_ns = last_frame_s * 1e9;
  std::int64_t last_wall_ns = 0;
  if (start_wall_ns > 0 && frames > 0 && std::abs(last_ns) < 9.2e18 &&
      !__builtin_add_overflow(start_wall_ns, static_cast<std::int64_t>(last_ns), &last_wall_ns))
    note += " (" + iso_time(last_wall_ns) + ")";
  return note;
}

const TakeTracker* TakeInfo::tracker(core::TrackerId id) const {
  for (const auto& t : trackers)
    if (t.id == id) return &t;
  return nullptr;
}

double Stream::frame_interval_s() const {
  if (frames.size() < 2) return 1.0 / 30.0;
  std::vector<double> d;
  d.reserve(frames.size() - 1);
  for (std::size_t i = 1; i < frames.size(); ++i) d.push_back(frames[i].time_s - frames[i - 1].time_s);
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  const double m = d[d.size() / 2];
  return m > 1e-6 ? m : 1.0 / 30.0;
}

TakeInfo read_take_info(const std::string& path) {
  if (is_legacy_mmh(path)) return read_legacy_mmh(path).info;
  auto db = open_take_db(path);
  TakeInfo info;
  info.path = path;
  info.format = "mhtake";
  try {
    sql::Stmt t(db,
                "SELECT name, format_version, hub_version, host, start_wall_ns, start_wall_iso, start_steady_ns, "
                "config_toml, clean_close, stop_reason, error, frames_dropped FROM takes WHERE id=1");
    if (!t.step()) throw TakeError(path + ": take has no takes row (created but never started)");
    info.name = t.col_text(0);
    info.format_version = static_cast<int>(t.col_int(1));
    info.hub_version = t.col_text(2);
    info.host = t.col_text(3);
    info.start_wall_ns = t.col_int(4);
    info.start_iso = t.col_text(5);
    info.start_steady_ns = t.col_int(6);
    info.config_toml = t.col_text(7);
    info.clean_close = t.col_int(8) != 0;
    info.stop_reason = t.col_text(9);
    info.error = t.col_text(10);
    info.frames_dropped = static_cast<std::uint64_t>(t.col_int(11));

    sql::Stmt tr(db, "SELECT tracker_id, type, kind, name, transform_json, info_json FROM trackers ORDER BY tracker_id");
    while (tr.step()) {
      TakeTracker k;
      k.id = static_cast<core::TrackerId>(tr.col_int(0));
      k.type = tr.col_text(1);
      k.kind = tr.col_text(2);
      k.name = tr.col_text(3);
      k.transform = parse_json(tr.col_text(4));
      k.info = parse_json(tr.col_text(5));
      info.trackers.push_back(std::move(k));
    }
    sql::Stmt s(db,
                "SELECT kind, tracker_id, count(*), min(receive_time_ns), max(receive_time_ns) FROM frames "
                "GROUP BY kind, tracker_id ORDER BY kind, tracker_id");
    double first = 1e300, last = 0;
    while (s.step()) {
      StreamSummary m;
      m.kind = s.col_int(0) == 0 ? FrameKind::Raw : FrameKind::Output;
      m.tracker_id = static_cast<core::TrackerId>(s.col_int(1));
      m.frames = static_cast<std::uint64_t>(s.col_int(2));
      m.first_s = seconds_between(info.start_steady_ns, s.col_int(3));
      m.last_s = seconds_between(info.start_steady_ns, s.col_int(4));
      first = std::min(first, m.first_s);
      last = std::max(last, m.last_s);
      info.frames += m.frames;
      info.streams.push_back(m);
    }
    if (info.frames > 0) {
      info.duration_s = last - first;
      info.last_frame_s = last;
    }
  } catch (const sql::SqliteError& e) {
    throw TakeError(path + ": " + e.what());
  }
  return info;
}

Stream read_stream(const std::string& path, FrameKind kind, core::TrackerId tracker_id, double range_start_s,
                   double range_end_s) {
  if (is_legacy_mmh(path)) {
    auto legacy = read_legacy_mmh(path, tracker_id);
    Stream out;
    out.kind = kind;
    out.tracker_id = tracker_id;
    for (const auto& f : legacy.stream.frames) {
      if (range_start_s >= 0 && f.time_s < range_start_s) continue;
      if (range_end_s >= 0 && f.time_s > range_end_s) break;
      StreamFrame g = f;
      g.first_skeleton = static_cast<std::uint32_t>(out.skeletons.size());
      for (std::size_t i = 0; i < f.skeleton_count; ++i) out.skeletons.push_back(legacy.stream.skeletons[f.first_skeleton + i]);
      out.frames.push_back(g);
    }
    return out;
  }
  auto db = open_take_db(path);
  Stream out;
  out.kind = kind;
  out.tracker_id = tracker_id;
  try {
    const std::int64_t start = db.query_int("SELECT start_steady_ns FROM takes WHERE id=1");
    const std::int64_t lo = range_start_s >= 0 ? add_seconds(start, range_start_s) : INT64_MIN;
    const std::int64_t hi = range_end_s >= 0 ? add_seconds(start, range_end_s) : INT64_MAX;
    sql::Stmt st(db,
                 "SELECT f.id, f.sequence, f.source_time_ns, f.receive_time_ns, s.slot, s.skeleton_id, s.source_id, "
                 "s.posture, s.joints FROM frames f LEFT JOIN skeletons s ON s.frame_id = f.id "
                 "WHERE f.kind = ? AND f.tracker_id = ? AND f.receive_time_ns BETWEEN ? AND ? "
                 "ORDER BY f.receive_time_ns, f.id, s.slot");
    st.bind(1, static_cast<std::int64_t>(kind)).bind(2, static_cast<std::int64_t>(tracker_id)).bind(3, lo).bind(4, hi);
    std::int64_t current = -1;
    while (st.step()) {
      const std::int64_t fid = st.col_int(0);
      if (fid != current) {
        current = fid;
        StreamFrame f;
        f.sequence = static_cast<std::uint64_t>(st.col_int(1));
        f.source_time_ns = st.col_null(2) ? core::kNoTime : st.col_int(2);
        f.time_s = seconds_between(start, st.col_int(3));
        f.first_skeleton = static_cast<std::uint32_t>(out.skeletons.size());
        out.frames.push_back(f);
      }
      if (st.col_null(4)) continue;  // a frame without skeletons
      if (out.frames.back().skeleton_count >= core::kMaxSkeletonsPerFrame) continue;
      if (st.col_bytes(8) != static_cast<int>(kJointBlobBytes))
        throw TakeError(path + ": frame " + std::to_string(fid) + ": joints blob has " + std::to_string(st.col_bytes(8)) +
                        " bytes, expected " + std::to_string(kJointBlobBytes));
      core::Skeleton s;
      s.id = static_cast<std::uint16_t>(st.col_int(5));
      s.source_id = static_cast<std::uint64_t>(st.col_int(6));
      const auto posture = st.col_int(7);
      s.posture = posture >= 0 && posture <= 5 ? static_cast<core::Posture>(posture) : core::Posture::Unknown;
      unpack_joints({static_cast<const std::uint8_t*>(st.col_blob(8)), kJointBlobBytes}, s);
      out.skeletons.push_back(s);
      ++out.frames.back().skeleton_count;
    }
  } catch (const sql::SqliteError& e) {
    throw TakeError(path + ": " + e.what());
  }
  return out;
}

bool is_legacy_mmh(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  char head[64] = {};
  in.read(head, sizeof head);
  std::string_view s(head, static_cast<std::size_t>(in.gcount()));
  if (s.starts_with("\xEF\xBB\xBF")) s.remove_prefix(3);
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r' || s.front() == '\n')) s.remove_prefix(1);
  return s.starts_with("<");
}

}  // namespace mh::record
