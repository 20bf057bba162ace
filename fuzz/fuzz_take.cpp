// libFuzzer: take files (.mhtake, SQLite) as `motionhub inspect/export/play` and the take
// tracker read them: record::read_take_info, then read_stream for every stream it lists
// (whole and a time range), recovery_note() and frame_interval_s().
//
// Two kinds of input:
//  - one starting with the SQLite header ("SQLite format 3\0") is the take file itself,
//    written as is (corrupted pages, wrong application_id, future versions...);
//  - anything else drives a valid schema filled with fuzzed rows (FuzzedDataProvider): the
//    takes row, trackers (text and JSON), frames (kinds, ids, times up to INT64_MIN/MAX) and
//    skeleton rows with joint blobs of any length and content.
// The file goes to a fresh temporary folder (with its -wal/-shm/-journal, removed after).
// A bad take must be a TakeError; anything else escaping is a finding.
#include <fuzzer/FuzzedDataProvider.h>
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "record/sqlite.hpp"
#include "record/take_format.hpp"
#include "record/take_reader.hpp"

namespace {

using namespace mh::record;

const std::string& take_path() {
  static const std::string path = [] {
    char tmpl[] = "/tmp/mh-fuzz-take-XXXXXX";
    const char* d = ::mkdtemp(tmpl);
    if (!d) std::abort();
    return std::string(d) + "/fuzz.mhtake";
  }();
  return path;
}

void remove_take(const std::string& p) {
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) std::remove((p + suffix).c_str());
}

void write_raw(const std::string& p, const std::uint8_t* data, std::size_t size) {
  std::FILE* f = std::fopen(p.c_str(), "wb");
  if (!f) std::abort();
  if (size && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
}

std::string text(FuzzedDataProvider& in, std::size_t max = 48) { return in.ConsumeRandomLengthString(max); }

// A take with the writer's schema and fuzzed rows. Inserts SQLite refuses (a duplicate
// primary key) are skipped: the reader only ever sees what SQLite stored.
void write_rows(const std::string& p, FuzzedDataProvider& in) {
  namespace sql = mh::record::sql;
  sql::Db db(p, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  db.exec("PRAGMA journal_mode=OFF; PRAGMA synchronous=OFF;");
  db.exec(schema_sql());
  db.exec("PRAGMA application_id=" + std::to_string(in.ConsumeBool() ? kApplicationId : in.ConsumeIntegral<std::int32_t>()));
  db.exec("PRAGMA user_version=" + std::to_string(in.ConsumeIntegralInRange<int>(0, kFormatVersion + 1)));
  auto run = [](sql::Stmt& st) {
    try {
      st.run();
    } catch (const sql::SqliteError&) {
    }
  };
  if (in.ConsumeBool()) {
    sql::Stmt t(db,
                "INSERT INTO takes (id, name, format_version, hub_version, host, start_wall_ns, start_wall_iso, "
                "start_steady_ns, config_toml, clean_close, stop_reason, error, frames_written, frames_dropped) "
                "VALUES (1, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
    t.bind(1, text(in)).bind(2, in.ConsumeIntegral<std::int64_t>()).bind(3, text(in)).bind(4, text(in));
    t.bind(5, in.ConsumeIntegral<std::int64_t>()).bind(6, text(in)).bind(7, in.ConsumeIntegral<std::int64_t>());
    t.bind(8, text(in, 256)).bind(9, in.ConsumeIntegral<std::int64_t>());
    if (in.ConsumeBool()) t.bind(10, text(in)); else t.bind_null(10);
    if (in.ConsumeBool()) t.bind(11, text(in)); else t.bind_null(11);
    t.bind(12, in.ConsumeIntegral<std::int64_t>()).bind(13, in.ConsumeIntegral<std::int64_t>());
    run(t);
  }
  const int trackers = in.ConsumeIntegralInRange(0, 3);
  for (int i = 0; i < trackers; ++i) {
    sql::Stmt t(db,
                "INSERT INTO trackers (tracker_id, type, kind, name, transform_json, info_json, recorded_at_ns) "
                "VALUES (?, ?, ?, ?, ?, ?, 0)");
    t.bind(1, in.ConsumeBool() ? std::int64_t{in.ConsumeIntegralInRange(0, 4)} : in.ConsumeIntegral<std::int64_t>());
    t.bind(2, text(in)).bind(3, text(in)).bind(4, text(in)).bind(5, text(in, 128)).bind(6, text(in, 128));
    run(t);
  }
  std::vector<std::uint8_t> blob;
  const int frames = in.ConsumeIntegralInRange(0, 8);
  for (int i = 0; i < frames; ++i) {
    sql::Stmt f(db,
                "INSERT INTO frames (id, kind, tracker_id, sequence, source_time_ns, receive_time_ns, skeleton_count) "
                "VALUES (?, ?, ?, ?, ?, ?, ?)");
    const std::int64_t id = in.ConsumeIntegralInRange(0, 16);
    f.bind(1, id).bind(2, std::int64_t{in.ConsumeIntegralInRange(-1, 2)});
    f.bind(3, in.ConsumeBool() ? std::int64_t{in.ConsumeIntegralInRange(0, 4)} : in.ConsumeIntegral<std::int64_t>());
    f.bind(4, in.ConsumeIntegral<std::int64_t>());
    if (in.ConsumeBool()) f.bind(5, in.ConsumeIntegral<std::int64_t>()); else f.bind_null(5);
    f.bind(6, in.ConsumeIntegral<std::int64_t>()).bind(7, std::int64_t{in.ConsumeIntegralInRange(0, 20)});
    run(f);
    const int skeletons = in.ConsumeIntegralInRange(0, 3);
    for (int s = 0; s < skeletons; ++s) {
      sql::Stmt k(db,
                  "INSERT INTO skeletons (frame_id, slot, skeleton_id, source_id, posture, joints) "
                  "VALUES (?, ?, ?, ?, ?, ?)");
      k.bind(1, id).bind(2, std::int64_t{in.ConsumeIntegralInRange(0, 20)}).bind(3, in.ConsumeIntegral<std::int64_t>());
      k.bind(4, in.ConsumeIntegral<std::int64_t>()).bind(5, std::int64_t{in.ConsumeIntegralInRange(-1, 7)});
      const std::size_t n = in.ConsumeBool() ? kJointBlobBytes : in.ConsumeIntegralInRange<std::size_t>(0, 700);
      blob = in.ConsumeBytes<std::uint8_t>(n);
      blob.resize(n);  // short input: zero-padded
      k.bind_blob(6, blob.data(), static_cast<int>(blob.size()));
      run(k);
    }
  }
}

void read_everything(const std::string& p) {
  TakeInfo info;
  try {
    info = read_take_info(p);
  } catch (const TakeError&) {
    return;
  }
  (void)info.recovery_note();
  for (const auto& s : info.streams) {
    for (auto [lo, hi] : {std::pair{-1.0, -1.0}, std::pair{0.0, 1.0}}) {
      Stream st;
      try {
        st = read_stream(p, s.kind, s.tracker_id, lo, hi);
      } catch (const TakeError&) {
        continue;
      }
      for (const auto& f : st.frames)
        if (std::size_t{f.first_skeleton} + f.skeleton_count > st.skeletons.size()) __builtin_trap();
      (void)st.frame_interval_s();
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& p = take_path();
  remove_take(p);
  static constexpr char kHeader[] = "SQLite format 3";  // with its NUL: 16 bytes
  if (size >= sizeof kHeader && std::equal(kHeader, kHeader + sizeof kHeader, data)) {
    write_raw(p, data, size);
  } else {
    FuzzedDataProvider in(data, size);
    try {
      write_rows(p, in);
    } catch (const mh::record::sql::SqliteError&) {
      remove_take(p);
      return 0;
    }
  }
  read_everything(p);
  remove_take(p);
  return 0;
}
