// core::PlaybackClock (pause, resume, seek, speed, loop, range, jumps and laps, concurrent
// readers), the playback command parser with its error texts, the status object, and the
// playback loop on a fake source.
#include "core/playback_clock.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <random>
#include <thread>
#include <vector>

#include "support/tracker_harness.hpp"

namespace mh::core {
namespace {

using nlohmann::json;

constexpr std::int64_t kS = 1'000'000'000;

PlaybackSettings looping(double start, double end) {
  PlaybackSettings s;
  s.loop = true;
  s.range_start_s = start;
  s.range_end_s = end;
  return s;
}

// --- The clock -----------------------------------------------------------------------------

TEST(PlaybackClock, WaitsAtItsStartPositionThenRunsAtTheGivenSpeed) {
  PlaybackSettings s;
  s.speed = 2.0;
  PlaybackClock c(s, 1.0, 11.0);
  EXPECT_DOUBLE_EQ(c.now(0).time_s, 1.0);  // not started: waits at the range start
  EXPECT_EQ(c.steady_at(2.0, 0), INT64_MAX);
  c.start_once(100 * kS);
  c.start_once(200 * kS);  // the first start wins
  EXPECT_DOUBLE_EQ(c.now(100 * kS).time_s, 1.0);
  EXPECT_DOUBLE_EQ(c.now(102 * kS).time_s, 5.0);
  EXPECT_NEAR(static_cast<double>(c.steady_at(7.0, 102 * kS)), 103e9, 2);
  EXPECT_FALSE(c.now(104 * kS).ended);
  EXPECT_TRUE(c.now(106 * kS).ended);
  EXPECT_DOUBLE_EQ(c.now(106 * kS).time_s, 11.0);
}

TEST(PlaybackClock, StartsAtTheConfiguredPositionClampedIntoTheRange) {
  PlaybackSettings s;
  s.position_s = 4.0;
  PlaybackClock c(s, 0.0, 10.0);
  c.start_once(0);
  EXPECT_DOUBLE_EQ(c.now(1 * kS).time_s, 5.0);
  s.range_start_s = 6.0;
  PlaybackClock d(s, 0.0, 10.0);
  EXPECT_DOUBLE_EQ(d.now(0).time_s, 6.0);
}

TEST(PlaybackClock, PauseFreezesAndResumeContinuesFromThere) {
  PlaybackClock c({}, 0.0, 10.0);
  c.start_once(0);
  c.pause(2 * kS);
  EXPECT_TRUE(c.now(5 * kS).paused);
  EXPECT_DOUBLE_EQ(c.now(5 * kS).time_s, 2.0);
  EXPECT_EQ(c.steady_at(3.0, 5 * kS), INT64_MAX);
  c.pause(4 * kS);  // pausing again changes nothing
  EXPECT_DOUBLE_EQ(c.now(5 * kS).time_s, 2.0);
  c.resume(5 * kS);
  EXPECT_FALSE(c.now(6 * kS).paused);
  EXPECT_DOUBLE_EQ(c.now(6 * kS).time_s, 3.0);
}

TEST(PlaybackClock, StartPausedStaysOnItsStartUntilResumed) {
  PlaybackSettings s;
  s.start_paused = true;
  s.range_start_s = 2.0;
  PlaybackClock c(s, 0.0, 10.0);
  c.start_once(0);
  EXPECT_DOUBLE_EQ(c.now(3 * kS).time_s, 2.0);
  c.resume(3 * kS);
  EXPECT_DOUBLE_EQ(c.now(4 * kS).time_s, 3.0);
}

TEST(PlaybackClock, SeekIsAJumpClampedIntoTheRange) {
  PlaybackClock c({}, 0.0, 10.0);
  c.start_once(0);
  const auto before = c.now(1 * kS);
  c.seek(8.5, 1 * kS);
  const auto after = c.now(1 * kS);
  EXPECT_NE(after.seeks, before.seeks);
  EXPECT_EQ(after.laps, before.laps);
  EXPECT_DOUBLE_EQ(after.time_s, 8.5);
  c.seek(-3, 1 * kS);
  EXPECT_DOUBLE_EQ(c.now(1 * kS).time_s, 0.0);
  c.seek(99, 1 * kS);
  EXPECT_TRUE(c.now(1 * kS).ended);
  // A seek before the start is where the clock starts.
  PlaybackClock d({}, 0.0, 10.0);
  d.seek(4.0, 0);
  d.start_once(10 * kS);
  EXPECT_DOUBLE_EQ(d.now(11 * kS).time_s, 5.0);
}

TEST(PlaybackClock, SpeedChangeKeepsThePositionAndScalesWhatFollows) {
  PlaybackClock c({}, 0.0, 10.0);
  c.start_once(0);
  const auto seeks = c.now(2 * kS).seeks;
  c.set_speed(0.5, 2 * kS);
  EXPECT_DOUBLE_EQ(c.now(2 * kS).time_s, 2.0);
  EXPECT_DOUBLE_EQ(c.now(4 * kS).time_s, 3.0);
  EXPECT_EQ(c.now(4 * kS).seeks, seeks);  // not a jump
  EXPECT_DOUBLE_EQ(c.speed(), 0.5);
  c.set_speed(1e6, 4 * kS);
  EXPECT_DOUBLE_EQ(c.speed(), kMaxPlaybackSpeed);
  c.set_speed(-1, 4 * kS);
  EXPECT_DOUBLE_EQ(c.speed(), 1.0);
}

TEST(PlaybackClock, LoopWrapsIntoTheRangeAndCountsLaps) {
  PlaybackClock c(looping(2.0, 4.0), 0.0, 10.0);
  c.start_once(0);
  const auto n0 = c.now(0);
  EXPECT_DOUBLE_EQ(n0.time_s, 2.0);
  EXPECT_DOUBLE_EQ(c.now(1 * kS).time_s, 3.0);
  EXPECT_DOUBLE_EQ(c.now(3 * kS).time_s, 3.0);
  EXPECT_EQ(c.now(3 * kS).laps, n0.laps + 1);
  EXPECT_EQ(c.now(3 * kS).seeks, n0.seeks);  // a wrap is not a jump
  EXPECT_EQ(c.now(101 * kS).laps, n0.laps + 50);
  EXPECT_FALSE(c.now(100 * kS).ended);
  // Times of the current lap (raw 4..6 s): 3.5 s is due at 3.5 s, 2.5 s was due at 2.5 s.
  EXPECT_NEAR(static_cast<double>(c.steady_at(3.5, 3 * kS)), 3.5e9, 2);
  EXPECT_NEAR(static_cast<double>(c.steady_at(2.5, 3 * kS)), 2.5e9, 2);
  // Re-anchoring (speed, loop, pause) keeps the lap count, so playback does not jump.
  c.set_speed(1.0, 3 * kS);
  EXPECT_EQ(c.now(3 * kS).laps, n0.laps + 1);
  c.pause(3 * kS);
  c.resume(3 * kS);
  EXPECT_EQ(c.now(3 * kS).laps, n0.laps + 1);
  c.set_loop(false, 3 * kS);
  EXPECT_FALSE(c.loop());
  EXPECT_TRUE(c.now(5 * kS).ended);
  EXPECT_DOUBLE_EQ(c.now(5 * kS).time_s, 4.0);
}

TEST(PlaybackClock, RangeKeepsAPositionInsideMovesOneOutsideAndIsAJump) {
  PlaybackClock c({}, 0.0, 10.0);
  c.start_once(0);
  const auto seeks = c.now(5 * kS).seeks;
  c.set_range(1.0, 8.0, 5 * kS);
  EXPECT_DOUBLE_EQ(c.now(5 * kS).time_s, 5.0);
  EXPECT_NE(c.now(5 * kS).seeks, seeks);
  EXPECT_DOUBLE_EQ(c.range_start(), 1.0);
  EXPECT_DOUBLE_EQ(c.range_end(), 8.0);
  c.set_range(6.0, 7.0, 5 * kS);
  EXPECT_DOUBLE_EQ(c.now(5 * kS).time_s, 6.0);
  EXPECT_TRUE(c.now(6 * kS).ended);
  // Clamped to the source: never beyond its end, never empty.
  c.set_range(3.0, 50.0, 6 * kS);
  EXPECT_DOUBLE_EQ(c.range_end(), 10.0);
  c.set_range(9.0, 2.0, 6 * kS);
  EXPECT_GT(c.range_end(), c.range_start());
  EXPECT_DOUBLE_EQ(c.end_s(), 10.0);
}

TEST(PlaybackClock, SteadyAtRoundsUpSoTheTimeHasBeenReached) {
  PlaybackSettings s;
  s.speed = 3.0;
  PlaybackClock c(s, 0.0, 10.0);
  c.start_once(123);
  for (int k = 1; k < 300; ++k) {
    const double t = k * 0.01;
    EXPECT_GE(c.now(c.steady_at(t, 123)).time_s, t) << t;
  }
}

// Readers on several threads while a writer issues commands (fixed seed): every snapshot is
// one consistent state (the range is always written as [a, a + 1], so a torn read would show
// another length), inside its range, and jumps and laps never go backwards.
TEST(PlaybackClock, ConcurrentReadersSeeConsistentStatesWhileCommandsChangeIt) {
  PlaybackClock c(looping(0.0, 1.0), 0.0, 10.0);
  c.start_once(now_ns());
  std::atomic<bool> done{false};
  std::atomic<int> bad{0};
  std::atomic<std::uint64_t> reads{0};
  std::vector<std::thread> readers;
  for (int r = 0; r < 2; ++r)
    readers.emplace_back([&] {
      std::uint64_t seeks = 0, laps = 0;
      while (!done.load(std::memory_order_relaxed)) {
        const auto s = c.snapshot(now_ns());
        if (s.range_end_s - s.range_start_s != 1.0) ++bad;
        if (s.time_s < s.range_start_s || s.time_s > s.range_end_s) ++bad;
        if (s.speed < kMinPlaybackSpeed || s.speed > kMaxPlaybackSpeed) ++bad;
        if (s.seeks < seeks || s.laps < laps) ++bad;
        seeks = s.seeks;
        laps = s.laps;
        reads.fetch_add(1, std::memory_order_relaxed);
      }
    });
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> op(0, 5), slot(0, 36);
  for (int i = 0; i < 20000; ++i) {
    const std::int64_t now = now_ns();
    switch (op(rng)) {
      case 0: c.pause(now); break;
      case 1: c.resume(now); break;
      case 2: c.seek(slot(rng) * 0.25, now); break;
      case 3: c.set_speed(0.5 + slot(rng), now); break;
      case 4: c.set_loop(true, now); break;
      default: {
        const double a = slot(rng) * 0.25;
        c.set_range(a, a + 1.0, now);
      }
    }
  }
  // Let the readers overlap the writes at least a little before stopping them.
  while (reads.load() < 1000) std::this_thread::yield();
  done = true;
  for (auto& t : readers) t.join();
  EXPECT_EQ(bad.load(), 0);
}

// --- Commands ------------------------------------------------------------------------------

// 10 frames, 0.1 s apart: source end 1.0 s.
class TenFrames final : public PlaybackFrames {
 public:
  std::size_t count() const override { return 10; }
  double time_s(std::size_t i) const override { return 0.1 * static_cast<double>(i); }
};

struct CommandFixture : ::testing::Test {
  PlaybackClock clock{{}, 0.0, 1.0};
  TenFrames frames;
  std::string error;
  bool run(const std::string& name, const json& args) {
    error.clear();
    return apply_playback_command(clock, name, args, &frames, error, 0);
  }
  std::string fails(const std::string& name, const json& args) {
    EXPECT_FALSE(run(name, args)) << name << " " << args.dump();
    return error;
  }
};

TEST_F(CommandFixture, PauseResumeAndPlayAliasToggleThePause) {
  EXPECT_TRUE(run("pause", json::object()));
  EXPECT_TRUE(clock.now(0).paused);
  EXPECT_TRUE(run("resume", nullptr));
  EXPECT_FALSE(clock.now(0).paused);
  EXPECT_TRUE(run("pause", {}));
  EXPECT_TRUE(run("play", {}));
  EXPECT_FALSE(clock.now(0).paused);
}

TEST_F(CommandFixture, SeekByTimeOrFrameMovesTheClock) {
  EXPECT_TRUE(run("seek", {{"time", 0.45}}));
  EXPECT_DOUBLE_EQ(clock.now(0).time_s, 0.45);
  EXPECT_TRUE(run("seek", {{"frame", 7}}));
  EXPECT_DOUBLE_EQ(clock.now(0).time_s, frames.time_s(7));
  EXPECT_TRUE(run("seek", {{"frame", 3.0}}));  // an integral number is an index
  EXPECT_DOUBLE_EQ(clock.now(0).time_s, frames.time_s(3));
  EXPECT_TRUE(run("seek", {{"time", 1.0}}));  // the end itself
  EXPECT_TRUE(clock.now(0).ended);
}

TEST_F(CommandFixture, SeekRejectsBadInputNamingKeyAndExpectation) {
  EXPECT_EQ(fails("seek", json::object()), "seek: expected {\"time\": seconds} or {\"frame\": index}");
  EXPECT_EQ(fails("seek", 2.0), "seek: expected {\"time\": seconds} or {\"frame\": index}");
  EXPECT_EQ(fails("seek", {{"when", 1}}), "seek: expected {\"time\": seconds} or {\"frame\": index}");
  EXPECT_EQ(fails("seek", {{"time", 1}, {"frame", 1}}), "seek: give \"time\" or \"frame\", not both");
  EXPECT_EQ(fails("seek", {{"time", 1.5}}), "seek: \"time\" must be a number of seconds in 0..1 (got 1.5)");
  EXPECT_EQ(fails("seek", {{"time", -0.5}}), "seek: \"time\" must be a number of seconds in 0..1 (got -0.5)");
  EXPECT_EQ(fails("seek", {{"time", "soon"}}), "seek: \"time\" must be a number of seconds in 0..1 (got \"soon\")");
  EXPECT_EQ(fails("seek", {{"frame", 10}}), "seek: \"frame\" must be an integer in 0..9 (got 10)");
  EXPECT_EQ(fails("seek", {{"frame", -1}}), "seek: \"frame\" must be an integer in 0..9 (got -1)");
  EXPECT_EQ(fails("seek", {{"frame", 1.5}}), "seek: \"frame\" must be an integer in 0..9 (got 1.5)");
  EXPECT_EQ(fails("seek", {{"frame", nullptr}}), "seek: \"frame\" must be an integer in 0..9 (got null)");
  error.clear();
  EXPECT_FALSE(apply_playback_command(clock, "seek", {{"frame", 1}}, nullptr, error, 0));
  EXPECT_EQ(error,
            "seek: \"frame\" cannot be resolved before the source's frames are loaded; seek by \"time\" (s)");
  EXPECT_DOUBLE_EQ(clock.now(0).time_s, 0.0);  // nothing applied
}

TEST_F(CommandFixture, SpeedTakesAValueInItsRange) {
  EXPECT_TRUE(run("speed", {{"value", 2.5}}));
  EXPECT_DOUBLE_EQ(clock.speed(), 2.5);
  EXPECT_TRUE(run("speed", {{"value", 0.01}}));
  EXPECT_TRUE(run("speed", {{"value", 100}}));
  EXPECT_EQ(fails("speed", {{"value", 0}}), "speed: \"value\" must be a number in 0.01..100 (got 0)");
  EXPECT_EQ(fails("speed", {{"value", 1000}}), "speed: \"value\" must be a number in 0.01..100 (got 1000)");
  EXPECT_EQ(fails("speed", {{"value", true}}), "speed: \"value\" must be a number in 0.01..100 (got true)");
  EXPECT_EQ(fails("speed", json::object()), "speed: \"value\" must be a number in 0.01..100 (missing)");
  EXPECT_DOUBLE_EQ(clock.speed(), 100.0);
}

TEST_F(CommandFixture, LoopTakesABool) {
  EXPECT_TRUE(run("loop", {{"value", true}}));
  EXPECT_TRUE(clock.loop());
  EXPECT_TRUE(run("loop", {{"value", false}}));
  EXPECT_FALSE(clock.loop());
  EXPECT_EQ(fails("loop", {{"value", 1}}), "loop: \"value\" must be true or false (got 1)");
  EXPECT_EQ(fails("loop", {{"value", "yes"}}), "loop: \"value\" must be true or false (got \"yes\")");
  EXPECT_EQ(fails("loop", {}), "loop: \"value\" must be true or false (missing)");
}

TEST_F(CommandFixture, RangeTakesStartAndEndInsideTheSource) {
  EXPECT_TRUE(run("range", {{"start", 0.2}, {"end", 0.6}}));
  EXPECT_DOUBLE_EQ(clock.range_start(), 0.2);
  EXPECT_DOUBLE_EQ(clock.range_end(), 0.6);
  EXPECT_DOUBLE_EQ(clock.now(0).time_s, 0.2);
  EXPECT_EQ(fails("range", {{"end", 0.5}}), "range: \"start\" must be a number of seconds in 0..1 (missing)");
  EXPECT_EQ(fails("range", {{"start", 1.0}, {"end", 1.0}}),
            "range: \"start\" must be a number of seconds in 0..1 (got 1.0)");
  EXPECT_EQ(fails("range", {{"start", 0.5}, {"end", 0.5}}),
            "range: \"end\" must be a number of seconds greater than \"start\", at most 1 (got 0.5)");
  EXPECT_EQ(fails("range", {{"start", 0.5}, {"end", 2}}),
            "range: \"end\" must be a number of seconds greater than \"start\", at most 1 (got 2)");
  EXPECT_EQ(fails("range", {{"start", 0.5}}),
            "range: \"end\" must be a number of seconds greater than \"start\", at most 1 (missing)");
  EXPECT_DOUBLE_EQ(clock.range_end(), 0.6);  // unchanged by the rejected ones
}

TEST_F(CommandFixture, UnknownCommandListsTheKnownOnes) {
  EXPECT_EQ(fails("rewind", {}), "unknown command 'rewind' (known: pause, resume, seek, speed, loop, range, play)");
}

TEST(PlaybackStatus, HasEveryContractKeyWithItsType) {
  PlaybackSettings s;
  s.loop = true;
  s.speed = 2.0;
  s.range_start_s = 1.0;
  s.range_end_s = 3.0;
  PlaybackClock c(s, 0.0, 5.0);
  c.start_once(0);
  c.pause(kS / 2);
  const json j = playback_status(c, 10 * kS);
  EXPECT_EQ(j.size(), 7u) << j.dump();
  EXPECT_DOUBLE_EQ(j.at("position_s").get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(j.at("duration_s").get<double>(), 5.0);
  ASSERT_TRUE(j.at("range_s").is_array());
  EXPECT_EQ(j.at("range_s"), json::array({1.0, 3.0}));
  EXPECT_EQ(j.at("paused"), true);
  EXPECT_EQ(j.at("ended"), false);
  EXPECT_DOUBLE_EQ(j.at("speed").get<double>(), 2.0);
  EXPECT_EQ(j.at("loop"), true);
}

// --- The loop ------------------------------------------------------------------------------

// A tracker playing `n` frames `step` seconds apart through run_playback; frame i is
// published with sequence i.
class FakePlayback final : public Tracker, private PlaybackSource {
 public:
  FakePlayback(std::size_t n, double step, const PlaybackSettings& s)
      : n_(n), step_(step), clock_(s, 0.0, static_cast<double>(n) * step) {}
  void run(TrackerContext& ctx) override { run_playback(ctx, clock_, *this); }
  nlohmann::json info() const override { return {{"playback", playback_status(clock_)}}; }
  bool command(const std::string& name, const nlohmann::json& args, std::string& error) override {
    return apply_playback_command(clock_, name, args, this, error);
  }

 private:
  std::size_t count() const override { return n_; }
  double time_s(std::size_t i) const override { return static_cast<double>(i) * step_; }
  double interval_s() const override { return step_; }
  void publish(TrackerContext& ctx, std::size_t i) override {
    Frame* f = ctx.begin_frame();
    if (!f) return;
    f->sequence = i;
    ctx.publish();
  }
  std::size_t n_;
  double step_;
  PlaybackClock clock_;
};

std::vector<std::uint64_t> sequences(const std::vector<Frame>& frames, std::size_t from = 0) {
  std::vector<std::uint64_t> s;
  for (std::size_t i = from; i < frames.size(); ++i) s.push_back(frames[i].sequence);
  return s;
}

TEST(RunPlayback, PublishesEveryFrameOfTheRangeInOrderThenFinishes) {
  PlaybackSettings s;
  s.range_start_s = 0.05;  // frame 5
  s.range_end_s = 0.15;    // frames up to 14
  testing::TrackerHarness h(std::make_unique<FakePlayback>(30, 0.01, s));
  h.start();
  const auto& f = h.collect(1000);
  EXPECT_EQ(sequences(f), (std::vector<std::uint64_t>{5, 6, 7, 8, 9, 10, 11, 12, 13, 14}));
  EXPECT_EQ(h.stats().state.load(), TrackerState::Finished);
  EXPECT_TRUE(h.tracker().info()["playback"]["ended"].get<bool>());
}

TEST(RunPlayback, AWrapFinishesTheLapThenStartsAgainFromTheRangeStart) {
  testing::TrackerHarness h(std::make_unique<FakePlayback>(10, 0.01, looping(0.03, 0.07)));
  h.start();
  const auto f = h.collect(10);
  h.stop();
  ASSERT_GE(f.size(), 10u);
  const auto seq = sequences(f);
  EXPECT_EQ(std::vector<std::uint64_t>(seq.begin(), seq.begin() + 10),
            (std::vector<std::uint64_t>{3, 4, 5, 6, 3, 4, 5, 6, 3, 4}));
}

// Frames 1 ms apart: by the time the loop notices a seek the clock has moved on by a frame or
// more, yet the sought frame is shown first, then its successors in order.
TEST(RunPlayback, SeekWhilePlayingShowsTheSoughtFrameFirstThenItsSuccessors) {
  testing::TrackerHarness h(std::make_unique<FakePlayback>(3000, 0.001, PlaybackSettings{}));
  h.start();
  h.collect(3);
  std::string err;
  ASSERT_TRUE(h.tracker().command("seek", {{"frame", 2000}}, err)) << err;
  const std::size_t at = h.await_sequence(2000);
  ASSERT_NE(at, SIZE_MAX) << "frame 2000 never published";
  ASSERT_GT(at, 0u);
  EXPECT_LT(h.frames()[at - 1].sequence, 1900u);  // reached by the jump, not by playing on
  const auto& f = h.collect(at + 20);
  ASSERT_GE(f.size(), at + 20);
  for (std::size_t i = at; i < at + 20; ++i) EXPECT_EQ(f[i].sequence, 2000 + (i - at));
}

TEST(RunPlayback, SeekWhilePausedShowsThatFrameAtOnceAndHoldsIt) {
  testing::TrackerHarness h(std::make_unique<FakePlayback>(1000, 0.01, PlaybackSettings{}));
  h.start();
  h.collect(2);
  std::string err;
  ASSERT_TRUE(h.tracker().command("pause", {}, err)) << err;
  ASSERT_TRUE(h.tracker().command("seek", {{"frame", 600}}, err)) << err;
  // The first frame 600 arrives (the jump), then keep-alive repeats of it.
  const std::size_t at = h.await_sequence(600);
  ASSERT_NE(at, SIZE_MAX) << "frame 600 never published";
  const auto& f = h.collect(at + 4);
  ASSERT_GE(f.size(), at + 4);
  for (std::size_t i = at; i < at + 4; ++i) EXPECT_EQ(f[i].sequence, 600u);
  EXPECT_DOUBLE_EQ(h.tracker().info()["playback"]["position_s"].get<double>(), 6.0);
  ASSERT_TRUE(h.tracker().command("resume", {}, err)) << err;
  std::size_t i = f.size();
  const auto& g = h.collect(i + 3);
  while (i < g.size() && g[i].sequence == 600) ++i;
  ASSERT_LT(i, g.size());
  EXPECT_EQ(g[i].sequence, 601u);
}

}  // namespace
}  // namespace mh::core
