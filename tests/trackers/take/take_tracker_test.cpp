// The "take" tracker: recorded timing, sequences, shared clock across trackers of one file,
// pause/seek/speed commands, .mmh playback and configuration errors.
#include <gtest/gtest.h>

#include <fstream>
#include <thread>

#include "../../record/take_test_util.hpp"
#include "support/tracker_harness.hpp"
#include "trackers/take/take_tracker.hpp"
#include "support/wait.hpp"

using namespace mh;
using namespace std::chrono_literals;

namespace {

std::unique_ptr<core::Tracker> make(nlohmann::json params) {
  const auto type = trackers::take::tracker_type();
  if (auto err = core::validate_params(type.params, params)) throw core::ConfigError(err->key, err->message);
  return type.create(core::Params(params), core::FactoryEnv{});
}

using mh::testing::wait_until;

}  // namespace

TEST(TakeTracker, ReplaysEveryFrameWithRecordedSequencesAndTiming) {
  mh::testing::TempDir dir;
  const auto path = mh::testing::write_take(dir.path, 2, 50, 1.0);
  mh::testing::TrackerHarness h(make({{"file", path.string()}, {"tracker", 2}}), 9);
  h.start();
  const auto& frames = h.collect(1000, 5s);  // ends by itself: no loop
  ASSERT_EQ(frames.size(), 50u);
  EXPECT_EQ(h.stats().state.load(), core::TrackerState::Finished);
  for (std::size_t i = 0; i < frames.size(); ++i) ASSERT_EQ(frames[i].sequence, i);
  EXPECT_EQ(frames[0].skeletons[0].source_id, 100u);
  EXPECT_EQ(frames[0].source_time_ns, 5'000'000'000 + 2'000'000);
  // Recorded at 50 Hz: 49 intervals of 20 ms.
  const double span = (frames.back().receive_time_ns - frames.front().receive_time_ns) * 1e-9;
  EXPECT_NEAR(span, 0.98, 0.05);
}

TEST(TakeTracker, SpeedScalesTheTiming) {
  mh::testing::TempDir dir;
  const auto path = mh::testing::write_take(dir.path, 1, 50, 2.0);
  mh::testing::TrackerHarness h(make({{"file", path.string()}, {"tracker", 1}, {"speed", 4.0}}));
  h.start();
  const auto& frames = h.collect(1000, 5s);
  ASSERT_EQ(frames.size(), 100u);
  const double span = (frames.back().receive_time_ns - frames.front().receive_time_ns) * 1e-9;
  EXPECT_NEAR(span, 1.98 / 4, 0.05);
}

TEST(TakeTracker, TrackersOfOneFileShareTheClockForPauseAndSeek) {
  mh::testing::TempDir dir;
  const auto path = mh::testing::write_take(dir.path, 2, 50, 4.0);
  mh::testing::TrackerHarness a(make({{"file", path.string()}, {"tracker", 1}, {"loop", true}}), 1);
  mh::testing::TrackerHarness b(make({{"file", path.string()}, {"tracker", 2}, {"loop", true}}), 2);
  a.start();
  b.start();
  a.collect(10);
  b.collect(10);
  std::string err;
  ASSERT_TRUE(a.tracker().command("pause", {}, err)) << err;
  // Both are paused: b's position freezes too.
  const double pos = b.tracker().info()["playback"]["position_s"].get<double>();
  EXPECT_TRUE(b.tracker().info()["playback"]["paused"].get<bool>());
  std::this_thread::sleep_for(150ms);  // the time that must NOT advance the position
  EXPECT_DOUBLE_EQ(b.tracker().info()["playback"]["position_s"].get<double>(), pos);
  // Seek by frame through b: a jumps as well.
  ASSERT_TRUE(b.tracker().command("seek", {{"frame", 150}}, err)) << err;
  const std::size_t before = a.frames().size();
  ASSERT_TRUE(wait_until([&] { return a.collect(before + 1, 1s).size() > before && a.frames().back().sequence == 150; }));
  EXPECT_NEAR(a.tracker().info()["playback"]["position_s"].get<double>(), 3.002, 0.01);
  ASSERT_TRUE(a.tracker().command("resume", {}, err));
  // b plays on from the seek too (its ring may still hold repeats of the frame it paused on).
  EXPECT_NE(b.await_sequence(151), SIZE_MAX);
  EXPECT_FALSE(a.tracker().command("seek", {{"when", 1}}, err));
  EXPECT_NE(err.find("seek"), std::string::npos);
  EXPECT_FALSE(a.tracker().command("speed", {{"value", 0}}, err));
  EXPECT_FALSE(a.tracker().command("rewind", {}, err));
}

TEST(TakeTracker, PlaybackStatusAndRangeAreSharedByTheTrackersOfOneFile) {
  mh::testing::TempDir dir;
  const auto path = mh::testing::write_take(dir.path, 2, 50, 2.0);
  mh::testing::TrackerHarness a(make({{"file", path.string()}, {"tracker", 1}, {"paused", true}}), 1);
  mh::testing::TrackerHarness b(make({{"file", path.string()}, {"tracker", 2}}), 2);
  std::string err;
  ASSERT_TRUE(b.tracker().command("range", {{"start", 0.5}, {"end", 1.0}}, err)) << err;
  ASSERT_TRUE(b.tracker().command("speed", {{"value", 3.0}}, err)) << err;
  const nlohmann::json p = a.tracker().info()["playback"];
  EXPECT_DOUBLE_EQ(p["position_s"].get<double>(), 0.5);
  EXPECT_EQ(p["range_s"], nlohmann::json::array({0.5, 1.0}));
  EXPECT_GT(p["duration_s"].get<double>(), 1.99);  // the take's full length (last frame + one interval)
  EXPECT_LT(p["duration_s"].get<double>(), 2.05);
  EXPECT_TRUE(p["paused"].get<bool>());  // the first opener's settings win
  EXPECT_FALSE(p["ended"].get<bool>());
  EXPECT_DOUBLE_EQ(p["speed"].get<double>(), 3.0);
  EXPECT_FALSE(p["loop"].get<bool>());
  // Paused, both show the range's first frame; played, both stop at the range end.
  a.start();
  b.start();
  ASSERT_FALSE(a.collect(1).empty());
  ASSERT_FALSE(b.collect(1).empty());
  ASSERT_TRUE(a.tracker().command("play", {}, err)) << err;
  const auto& fa = a.collect(1000, 5s);
  const auto& fb = b.collect(1000, 5s);
  ASSERT_FALSE(fa.empty());
  ASSERT_FALSE(fb.empty());
  EXPECT_EQ(fa.front().sequence, 25u);  // first frame at or after 0.5 s (0.501 s)
  EXPECT_EQ(fb.front().sequence, 25u);
  EXPECT_EQ(fa.back().sequence, 49u);   // last before 1.0 s
  EXPECT_EQ(fb.back().sequence, 49u);
  EXPECT_TRUE(b.tracker().info()["playback"]["ended"].get<bool>());
}

TEST(TakeTracker, RangeStartPausedShowsTheStartFrameAndWaits) {
  mh::testing::TempDir dir;
  const auto path = mh::testing::write_take(dir.path, 1, 50, 2.0);
  mh::testing::TrackerHarness h(make({{"file", path.string()}, {"tracker", 1}, {"start", 1.0}, {"end", 1.5},
                                      {"paused", true}}));
  h.start();
  const auto& f = h.collect(2, 3s);  // the start frame, then a keep-alive repeat
  ASSERT_GE(f.size(), 2u);
  EXPECT_EQ(f[0].sequence, 50u);  // the range's first frame (1.001 s)
  EXPECT_EQ(f[1].sequence, f[0].sequence);
  std::string err;
  ASSERT_TRUE(h.tracker().command("resume", {}, err));
  const auto& all = h.collect(1000, 3s);
  EXPECT_EQ(h.stats().state.load(), core::TrackerState::Finished);
  EXPECT_LE(all.back().sequence, 75u);  // stops at the range end (1.5 s)
  EXPECT_GE(all.back().sequence, 74u);
}

TEST(TakeTracker, PlaysOriginalMotionHubMmhRecordings) {
  mh::testing::TempDir dir;
  const auto p = dir.path / "old.mmh";
  {
    std::ofstream o(p);
    o << "<Frames>";
    for (int f = 0; f < 10; ++f) {
      o << "<Frame_" << f << "><Skeleton_0><Joint_HIPS><position><x>" << f
        << "</x><y>1</y><z>0</z></position><rotation><x>0</x><y>0</y><z>0</z><w>1</w></rotation>"
           "<confidence>3</confidence></Joint_HIPS></Skeleton_0><frametime>0.02</frametime></Frame_"
        << f << ">";
    }
    o << "</Frames>";
  }
  mh::testing::TrackerHarness h(make({{"file", p.string()}}), 4);
  h.start();
  const auto& frames = h.collect(100, 3s);
  ASSERT_EQ(frames.size(), 10u);
  EXPECT_FLOAT_EQ(frames[7].skeletons[0][core::Joint::Hips].position.x(), 7.0f);
  EXPECT_EQ(frames[7].skeletons[0][core::Joint::Hips].confidence, core::Confidence::High);
}

TEST(TakeTracker, ConfigErrorsNameTheKey) {
  mh::testing::TempDir dir;
  const auto path = mh::testing::write_take(dir.path, 1, 50, 0.2);
  try {
    make({{"file", path.string()}, {"tracker", 7}});
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_EQ(e.key(), "tracker");
    EXPECT_NE(std::string(e.what()).find("it has: 1"), std::string::npos) << e.what();
  }
  try {
    make({{"file", (dir.path / "none.mhtake").string()}});
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_EQ(e.key(), "file");
  }
}
