// The real-time recorder: takes, drops, a full disk, and a kill -9 in the middle of a take.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "core/time.hpp"
#include "record/take_reader.hpp"
#include "record/take_writer.hpp"
#include "take_test_util.hpp"
#include "support/wait.hpp"

using namespace mh;
using namespace std::chrono_literals;

namespace {

using mh::testing::wait_until;

record::RecorderOptions options(const std::filesystem::path& folder) {
  record::RecorderOptions o;
  o.folder = folder;
  o.name_pattern = "rec";
  o.hub_version = "test";
  return o;
}

}  // namespace

TEST(Recorder, RecordsRawOutputAndEventsIntoACleanTake) {
  mh::testing::TempDir dir;
  auto o = options(dir.path);
  o.hub_status = [] {
    return nlohmann::json{{"trackers", {{{"id", 3}, {"type", "bvh"}, {"kind", "tracker"}, {"name", "demo"},
                                         {"transform", {{"position", {0, 1, 0}}}}, {"info", {{"file", "x.bvh"}}}}}}};
  };
  auto rec = record::Recorder::create(o);
  rec->launch();
  mh::testing::RigidFigure fig(1);
  // Not recording: frames are ignored, not queued.
  rec->push_raw(mh::testing::figure_frame(fig, 3, 0, 0, core::now_ns()));
  const auto started = rec->start();
  ASSERT_TRUE(started.ok) << started.error;
  EXPECT_TRUE(rec->recording());
  const auto t0 = core::now_ns();
  for (int i = 0; i < 50; ++i) {
    const auto f = mh::testing::figure_frame(fig, 3, static_cast<std::uint64_t>(i), i / 100.0, t0, 2);
    rec->push_raw(f);
    rec->push_output(f);
  }
  rec->push_event({core::HubEvent::Kind::SkeletonAppeared, 3, 1});
  const auto stopped = rec->stop();
  ASSERT_TRUE(stopped.ok) << stopped.error;
  EXPECT_EQ(stopped.file, started.file);
  EXPECT_FALSE(rec->recording());
  EXPECT_EQ(rec->frames_written(), 100u);
  EXPECT_EQ(rec->frames_dropped(), 0u);
  rec->shutdown();

  const auto info = record::read_take_info(started.file);
  EXPECT_TRUE(info.clean_close);
  EXPECT_EQ(info.frames, 100u);
  ASSERT_EQ(info.trackers.size(), 1u);
  EXPECT_EQ(info.trackers[0].type, "bvh");
  EXPECT_EQ(info.trackers[0].info["file"], "x.bvh");
  const auto s = record::read_stream(started.file, record::FrameKind::Output, 3);
  ASSERT_EQ(s.frames.size(), 50u);
  EXPECT_EQ(s.frames[10].skeleton_count, 2);
  EXPECT_EQ(s.skeletons[s.frames[10].first_skeleton + 1].source_id, 101u);
  EXPECT_EQ(s.skeletons[s.frames[10].first_skeleton + 1].id, 1);
  // No WAL left beside a cleanly closed take.
  EXPECT_FALSE(std::filesystem::exists(started.file + "-wal") && std::filesystem::file_size(started.file + "-wal") > 0);
}

TEST(Recorder, SecondTakeGetsANewFileAndToggleAlternates) {
  mh::testing::TempDir dir;
  auto rec = record::Recorder::create(options(dir.path));
  rec->launch();
  const auto a = rec->toggle();
  ASSERT_TRUE(a.ok);
  EXPECT_TRUE(rec->recording());
  EXPECT_TRUE(rec->toggle().ok);
  EXPECT_FALSE(rec->recording());
  const auto b = rec->start();
  ASSERT_TRUE(b.ok);
  EXPECT_NE(a.file, b.file);
  rec->shutdown();  // closes the open take cleanly
  EXPECT_TRUE(record::read_take_info(b.file).clean_close);
}

TEST(Recorder, FullQueueDropsAndCountsInsteadOfBlocking) {
  mh::testing::TempDir dir;
  auto o = options(dir.path);
  o.queue_frames = 16;
  auto rec = record::Recorder::create(o);
  rec->launch();
  ASSERT_TRUE(rec->start().ok);
  mh::testing::RigidFigure fig(2);
  const auto f = mh::testing::figure_frame(fig, 1, 0, 0, core::now_ns(), 16);
  const auto t0 = core::now_ns();
  for (int i = 0; i < 2000; ++i) rec->push_raw(f);
  const auto push_ns = core::now_ns() - t0;
  const auto stopped = rec->stop();
  ASSERT_TRUE(stopped.ok);
  EXPECT_GT(rec->frames_dropped(), 0u);
  EXPECT_EQ(rec->frames_written() + rec->frames_dropped(), 2000u);
  EXPECT_EQ(rec->status()["frames_dropped"], rec->frames_dropped());
  // Never blocked: 2000 full frames copied in well under the writer's 10 ms poll x 2000.
  EXPECT_LT(push_ns, 2'000'000'000);
  rec->shutdown();
  const auto info = record::read_take_info(stopped.file);
  EXPECT_EQ(info.frames_dropped, rec->frames_dropped());
}

TEST(Recorder, FullDiskEndsTheTakeKeepsCommittedFramesAndReportsTheError) {
  mh::testing::TempDir dir;
  auto o = options(dir.path);
  o.max_bytes = 2'000'000;  // PRAGMA max_page_count: SQLITE_FULL as on a full disk
  auto rec = record::Recorder::create(o);
  rec->launch();
  const auto started = rec->start();
  ASSERT_TRUE(started.ok);
  mh::testing::RigidFigure fig(3);
  const auto t0 = core::now_ns();
  std::uint64_t seq = 0;
  // About 1000 frames/s of two skeletons (1.3 MB/s): several batches commit before it fills.
  ASSERT_TRUE(wait_until([&] {
    for (int i = 0; i < 2; ++i, ++seq) rec->push_raw(mh::testing::figure_frame(fig, 1, seq, seq / 100.0, t0, 2));
    return !rec->recording();
  })) << "the take never filled";
  EXPECT_TRUE(rec->status()["failed"].get<bool>());
  const std::string err = rec->last_error();
  EXPECT_NE(err.find("full"), std::string::npos) << err;
  // The recorder stays usable: the hub keeps running, later frames are simply not recorded.
  rec->push_raw(mh::testing::figure_frame(fig, 1, seq, seq / 100.0, t0));
  rec->shutdown();

  const auto info = record::read_take_info(started.file);
  EXPECT_FALSE(info.clean_close);
  EXPECT_GT(info.frames, 100u);
  EXPECT_NE(info.recovery_note(), "");
  const auto s = record::read_stream(started.file, record::FrameKind::Raw, 1);
  ASSERT_FALSE(s.frames.empty());
  for (std::size_t i = 1; i < s.frames.size(); ++i) ASSERT_EQ(s.frames[i].sequence, s.frames[i - 1].sequence + 1);
}

// The child half of the crash test: records a synthetic source at 100 Hz until killed,
// reporting each queued frame's receive time on stdout. Runs only when the parent sets
// MH_CRASH_CHILD_DIR.
TEST(RecorderCrashChild, RecordUntilKilled) {
  const char* dir = std::getenv("MH_CRASH_CHILD_DIR");
  if (!dir) GTEST_SKIP() << "helper process for Recorder.KillNineMidTakeLosesAtMostHalfASecond";
  auto o = options(dir);
  auto rec = record::Recorder::create(o);
  rec->launch();
  const auto r = rec->start();
  std::printf("file %s\n", r.file.c_str());
  std::fflush(stdout);
  mh::testing::RigidFigure fig(4);
  const auto t0 = core::now_ns();
  for (std::uint64_t seq = 0;; ++seq) {
    auto f = mh::testing::figure_frame(fig, 1, seq, seq / 100.0, t0);
    f.receive_time_ns = core::now_ns();
    rec->push_raw(f);
    std::printf("t %lld\n", static_cast<long long>(f.receive_time_ns));
    std::fflush(stdout);
    std::this_thread::sleep_until(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(t0 + static_cast<std::int64_t>(seq + 1) * 10'000'000)));
  }
}

TEST(Recorder, KillNineMidTakeLosesAtMostHalfASecond) {
  mh::testing::TempDir dir;
  int out[2];
  ASSERT_EQ(::pipe(out), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::dup2(out[1], STDOUT_FILENO);
    ::close(out[0]);
    ::setenv("MH_CRASH_CHILD_DIR", dir.path.c_str(), 1);
    char self[4096];
    const auto n = ::readlink("/proc/self/exe", self, sizeof self - 1);
    self[n > 0 ? n : 0] = 0;
    ::execl(self, self, "--gtest_filter=RecorderCrashChild.RecordUntilKilled", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(out[1]);
  FILE* in = ::fdopen(out[0], "r");
  char line[512];
  std::string file;
  long long first = 0, last = 0;
  // Await the child's own reports (no sleeping): kill it 1.5 s of recording after its first frame.
  while (std::fgets(line, sizeof line, in)) {
    long long t = 0;
    char path[480];
    if (std::sscanf(line, "file %479s", path) == 1) file = path;
    else if (std::sscanf(line, "t %lld", &t) == 1) {
      if (!first) first = t;
      last = t;
      if (last - first >= 1'500'000'000) break;
    }
  }
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  std::fclose(in);
  ASSERT_TRUE(WIFSIGNALED(status));
  ASSERT_FALSE(file.empty());

  const auto info = record::read_take_info(file);
  EXPECT_TRUE(info.recovered());
  EXPECT_NE(info.recovery_note().find("recovered after an unclean stop, last frame at"), std::string::npos)
      << info.recovery_note();
  const auto s = record::read_stream(file, record::FrameKind::Raw, 1);
  ASSERT_FALSE(s.frames.empty());
  const double last_recorded_s = s.frames.back().time_s;
  const double killed_at_s = (last - info.start_steady_ns) * 1e-9;
  EXPECT_GE(last_recorded_s, killed_at_s - 0.5) << "lost more than the last 0.5 s";
  // Everything up to there is present and in order.
  for (std::size_t i = 1; i < s.frames.size(); ++i) ASSERT_EQ(s.frames[i].sequence, s.frames[i - 1].sequence + 1);
  EXPECT_EQ(s.frames.front().sequence, 0u);
}
