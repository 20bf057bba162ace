#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstdlib>
#include <cstring>
#include <fstream>

#include "record/take_format.hpp"
#include "record/take_reader.hpp"
#include "take_test_util.hpp"

using namespace mh;

TEST(TakeFormat, JointBlobIsLittleEndianFloatsAndConfidenceInWireOrder) {
  core::Skeleton s;
  s[core::Joint::Spine].position = {1.0f, -2.0f, 0.5f};
  s[core::Joint::Spine].rotation = Eigen::Quaternionf(0.5f, 0.5f, -0.5f, 0.5f);  // w, x, y, z
  s[core::Joint::Spine].confidence = core::Confidence::Medium;
  record::JointBlob blob{};
  record::pack_joints(s, blob.data());
  const std::uint8_t* spine = blob.data() + 29;  // joint 1
  float v[7];
  std::memcpy(v, spine, sizeof v);
  EXPECT_EQ(v[0], 1.0f);
  EXPECT_EQ(v[1], -2.0f);
  EXPECT_EQ(v[2], 0.5f);
  EXPECT_EQ(v[3], 0.5f);   // x
  EXPECT_EQ(v[4], -0.5f);  // y
  EXPECT_EQ(v[5], 0.5f);   // z
  EXPECT_EQ(v[6], 0.5f);   // w
  EXPECT_EQ(spine[28], 2);
  // 1.0f is 0x3f800000: little-endian bytes 00 00 80 3f.
  EXPECT_EQ(spine[0], 0x00);
  EXPECT_EQ(spine[3], 0x3f);
  EXPECT_EQ(blob.size(), 609u);

  core::Skeleton back;
  record::unpack_joints(blob, back);
  EXPECT_EQ(back[core::Joint::Spine].position, s[core::Joint::Spine].position);
  EXPECT_EQ(back[core::Joint::Spine].rotation.coeffs(), s[core::Joint::Spine].rotation.coeffs());
  EXPECT_EQ(back[core::Joint::Spine].confidence, core::Confidence::Medium);
}

TEST(TakeFormat, ReserveNeverOverwritesAnExistingTake) {
  mh::testing::TempDir dir;
  const auto a = record::reserve_take_file(dir.path / "sub", "take");
  const auto b = record::reserve_take_file(dir.path / "sub", "take");
  const auto c = record::reserve_take_file(dir.path / "sub", "take");
  EXPECT_EQ(a.filename(), "take.mhtake");
  EXPECT_EQ(b.filename(), "take_2.mhtake");
  EXPECT_EQ(c.filename(), "take_3.mhtake");
}

TEST(TakeFormat, NameFromPatternIsSanitised) {
  const auto n = record::take_name("take_%Y/%m:%d", 0);
  EXPECT_EQ(n.find('/'), std::string::npos);
  EXPECT_EQ(n.find(':'), std::string::npos);
  EXPECT_TRUE(n.starts_with("take_19"));
  EXPECT_EQ(record::take_name("..", 0), "take");
}

TEST(TakeFormat, DefaultFolderIsUnderTheUsersDataDirectory) {
  const char* old_xdg = std::getenv("XDG_DATA_HOME");
  const std::string saved = old_xdg ? old_xdg : "";
  ::setenv("XDG_DATA_HOME", "/data/home", 1);
  EXPECT_EQ(record::default_take_folder(), "/data/home/motionhub/takes");
  ::unsetenv("XDG_DATA_HOME");
  ::setenv("HOME", "/home/op", 1);
  EXPECT_EQ(record::default_take_folder(), "/home/op/.local/share/motionhub/takes");
  if (old_xdg) ::setenv("XDG_DATA_HOME", saved.c_str(), 1);
}

TEST(TakeSchema, TakeIsAWalSqliteDatabaseWithTheDocumentedTables) {
  mh::testing::TempDir dir;
  const auto path = mh::testing::write_take(dir.path, 2, 30, 1.0, true);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  auto one = [&](const char* sql) {
    sqlite3_stmt* st = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, sql, -1, &st, nullptr), SQLITE_OK) << sql;
    std::string v;
    if (sqlite3_step(st) == SQLITE_ROW) v = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
    return v;
  };
  EXPECT_EQ(one("PRAGMA journal_mode"), "wal");
  EXPECT_EQ(one("PRAGMA application_id"), std::to_string(record::kApplicationId));
  EXPECT_EQ(one("PRAGMA user_version"), "1");
  EXPECT_EQ(one("SELECT group_concat(name, ',') FROM (SELECT name FROM sqlite_master WHERE type='table' ORDER BY name)"),
            "events,frames,joint_names,skeletons,takes,trackers");
  EXPECT_EQ(one("SELECT clean_close FROM takes"), "1");
  EXPECT_EQ(one("SELECT count(*) FROM frames WHERE kind=0"), "60");
  EXPECT_EQ(one("SELECT count(*) FROM frames WHERE kind=1"), "60");
  EXPECT_EQ(one("SELECT DISTINCT length(joints) FROM skeletons"), "609");
  EXPECT_EQ(one("SELECT name FROM joint_names WHERE idx=20"), "HEAD");
  EXPECT_EQ(one("SELECT type FROM trackers WHERE tracker_id=2"), "synthetic");
  sqlite3_close(db);

  const auto info = record::read_take_info(path.string());
  EXPECT_TRUE(info.clean_close);
  EXPECT_EQ(info.recovery_note(), "");
  EXPECT_EQ(info.frames, 120u);
  ASSERT_EQ(info.trackers.size(), 2u);
  EXPECT_EQ(info.trackers[1].transform["position"][0], 2);
  EXPECT_EQ(info.streams.size(), 4u);
  const auto s = record::read_stream(path.string(), record::FrameKind::Raw, 1);
  ASSERT_EQ(s.frames.size(), 30u);
  EXPECT_NEAR(s.frames[1].time_s - s.frames[0].time_s, 1.0 / 30, 1e-6);
  EXPECT_EQ(s.frames[3].sequence, 3u);
  EXPECT_EQ(s.skeletons[0].source_id, 100u);
}

TEST(TakeReader, RejectsFilesThatAreNotTakes) {
  mh::testing::TempDir dir;
  const auto p = dir.path / "x.mhtake";
  { std::ofstream(p) << "hello"; }
  EXPECT_THROW(record::read_take_info(p.string()), record::TakeError);
  EXPECT_THROW(record::read_take_info((dir.path / "missing").string()), record::TakeError);
}

// Found by fuzz_take: a corrupted take whose start time and frame times are far apart (here
// INT64_MIN against the recorded receive times) overflowed the int64 difference (undefined
// behaviour; in practice a huge negative time). The difference is now taken in double.
TEST(TakeReader, TimesOfACorruptedTakeBeyondTheInt64RangeStayFiniteAndOrdered) {
  mh::testing::TempDir dir;
  const auto path = mh::testing::write_take(dir.path, 1, 30, 1.0);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "UPDATE takes SET start_steady_ns = -9223372036854775807 - 1", nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);

  const auto info = record::read_take_info(path.string());
  ASSERT_EQ(info.streams.size(), 1u);
  // 1e9 ns (the first frame) - INT64_MIN ns: about 9.22e9 s after the start, not before it.
  EXPECT_GT(info.streams[0].first_s, 9.2e9);
  EXPECT_GE(info.streams[0].last_s, info.streams[0].first_s);
  const auto s = record::read_stream(path.string(), record::FrameKind::Raw, 1);
  ASSERT_EQ(s.frames.size(), 30u);
  EXPECT_GT(s.frames.front().time_s, 9.2e9);
  EXPECT_GE(s.frames.back().time_s, s.frames.front().time_s);
  // A time range from such a start saturates instead of overflowing: nothing lies in it.
  EXPECT_TRUE(record::read_stream(path.string(), record::FrameKind::Raw, 1, 0.0, 1.0).frames.empty());
}

// Found by fuzz_take: the recovery note's wall time of the last frame converted
// last_frame_s * 1e9 to int64 even beyond its range (undefined behaviour) for a corrupted
// take; the wall time is now left out then, the note itself stays.
TEST(TakeReader, RecoveryNoteOfACorruptedTakeLeavesOutAWallTimeBeyondInt64) {
  record::TakeInfo info;
  info.start_wall_ns = 1'700'000'000'000'000'000;
  info.frames = 3;
  info.last_frame_s = 1e10;  // 1e19 ns
  EXPECT_EQ(info.recovery_note(), "recovered after an unclean stop, last frame at 10000000000.000 s");
  info.last_frame_s = 2.5;
  EXPECT_NE(info.recovery_note().find("last frame at 2.500 s (20"), std::string::npos) << info.recovery_note();
}
