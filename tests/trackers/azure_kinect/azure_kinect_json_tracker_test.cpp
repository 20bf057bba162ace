// The "azure-kinect-json" tracker: registration, factory errors, timing from the file's
// timestamps, loop, seek, pause, speed, multi-body frames, growing ids, malformed counts.
#include <gtest/gtest.h>

#include <fstream>

#include "core/registry.hpp"
#include "support/tracker_harness.hpp"
#include "trackers/azure_kinect/k4abt_documented_frames.hpp"
#include "trackers/azure_kinect_json/azure_kinect_json_tracker.hpp"
#include "trackers/azure_kinect_json/k4abt_json.hpp"

void mh_register_tracker_azure_kinect_json(mh::core::Registry& r);

namespace mh::trackers::azure_kinect_json {
namespace {

using nlohmann::json;

const std::string kData = MH_AK_TEST_DATA;

std::unique_ptr<core::Tracker> make(json params, core::FactoryEnv env = {}) {
  const core::TrackerType type = tracker_type();
  if (auto err = core::validate_params(type.params, params)) throw core::ConfigError(err->key, err->message);
  return type.create(core::Params(params), env);
}

// `frames` frames, frame k at start + k * step_usec (plus `extra_usec[k]` if given), one
// T-pose body whose pelvis x is k mm, so a skeleton tells which frame it came from.
std::string write_file(const std::string& name, int frames, std::int64_t step_usec,
                       const std::vector<std::int64_t>& extra_usec = {}) {
  K4abtRecording r;
  for (int k = 0; k < frames; ++k) {
    K4abtBody b = testing::k4abt::documented_tpose(1);
    b.joints[0].position_mm.x() = static_cast<float>(k);
    const std::int64_t extra = k < static_cast<int>(extra_usec.size()) ? extra_usec[k] : 0;
    r.frames.push_back({static_cast<std::uint64_t>(100 + k), 5'000'000 + k * step_usec + extra, {b}});
  }
  const std::string path = ::testing::TempDir() + "azure_kinect_json_test_" + name + ".json";
  std::ofstream(path) << write_k4abt_json(r);
  return path;
}

std::vector<std::uint64_t> sequences(const std::vector<core::Frame>& frames) {
  std::vector<std::uint64_t> s;
  for (const auto& f : frames) s.push_back(f.sequence);
  return s;
}

std::string config_error(json params) {
  try {
    make(std::move(params));
  } catch (const core::ConfigError& e) {
    return e.key() + ": " + e.what();
  }
  return "(no error)";
}

TEST(AzureKinectJsonTracker, RegistersAsAzureKinectJson) {
  core::Registry r;
  mh_register_tracker_azure_kinect_json(r);
  const core::TrackerType* t = r.trackers.find("azure-kinect-json");
  ASSERT_NE(t, nullptr);
  EXPECT_TRUE(std::any_of(t->params.begin(), t->params.end(), [](auto& p) { return p.key == "file" && p.required; }));
}

TEST(AzureKinectJsonTracker, BadFilesAreConfigErrorsNamingTheFile) {
  EXPECT_NE(config_error({{"file", kData + "/bad/truncated.json"}}).find("file: " + kData + "/bad/truncated.json"),
            std::string::npos);
  EXPECT_NE(config_error({{"file", "nowhere.json"}}).find("not found"), std::string::npos);
  EXPECT_NE(config_error({{"file", kData + "/walk.json"}, {"start_time", 10.0}}).find("start_time: "),
            std::string::npos);
  EXPECT_NE(config_error({{"file", kData + "/walk.json"}, {"max_file_mb", 0}}).find("max_file_mb"), std::string::npos);
}

TEST(AzureKinectJsonTracker, RelativePathsResolveAgainstTheConfigDirectory) {
  core::FactoryEnv env;
  env.base_dir = kData;
  EXPECT_NO_THROW(make({{"file", "tpose.json"}}, env));
}

TEST(AzureKinectJsonTracker, PlaysEveryFrameWithTheFilesTimingThenFinishes) {
  // Irregular timing as from a real device: 33 ms steps with one frame 40 ms late.
  const std::string path = write_file("order", 12, 33'333, {0, 0, 0, 0, 0, 40'000, 40'000, 40'000, 40'000, 40'000,
                                                            40'000, 40'000});
  testing::TrackerHarness h(make({{"file", path}, {"loop", false}}));
  h.start();
  const auto& frames = h.collect(1000);
  ASSERT_EQ(frames.size(), 12u);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(frames[k].sequence, 100 + k);
    const std::int64_t usec = 5'000'000 + static_cast<std::int64_t>(k) * 33'333 + (k >= 5 ? 40'000 : 0);
    EXPECT_EQ(frames[k].source_time_ns, usec * 1000);
    ASSERT_EQ(frames[k].skeleton_count, 1);
    EXPECT_NEAR(frames[k].skeletons[0][core::Joint::Hips].position.x(), 0.001 * static_cast<double>(k), 1e-6);
  }
  // Never early: the last frame is due (11 x 33.333 + 40) ms after the first.
  EXPECT_GE(frames.back().receive_time_ns - frames.front().receive_time_ns, 405'000'000);
  // ... and the late frame is held back by its 40 ms: due 5 x 33.333 + 40 ms after frame 0.
  EXPECT_GE(frames[5].receive_time_ns - frames[0].receive_time_ns, 200'000'000);
  EXPECT_EQ(h.stats().state.load(), core::TrackerState::Finished);
  EXPECT_EQ(h.stats().malformed.load(), 0u);
}

TEST(AzureKinectJsonTracker, SpeedScalesTheTimingButNotTheSourceTime) {
  const std::string path = write_file("speed", 20, 50'000);
  testing::TrackerHarness h(make({{"file", path}, {"loop", false}, {"speed", 5.0}}));
  h.start();
  const auto& frames = h.collect(1000);
  ASSERT_EQ(frames.size(), 20u);
  const auto elapsed = frames.back().receive_time_ns - frames.front().receive_time_ns;
  EXPECT_GE(elapsed, 185'000'000);  // 19 x 50 ms / 5
  EXPECT_LT(elapsed, 900'000'000);  // well under the 950 ms of normal speed
  EXPECT_EQ(frames.back().source_time_ns, (5'000'000 + 19 * 50'000) * 1000ll);
}

TEST(AzureKinectJsonTracker, LoopWrapsToTheFirstFrameOneFrameIntervalLater) {
  const std::string path = write_file("loop", 5, 10'000);
  testing::TrackerHarness h(make({{"file", path}}));
  h.start();
  const auto frames = h.collect(12);
  h.stop();
  ASSERT_GE(frames.size(), 12u);
  const std::vector<std::uint64_t> expected = {100, 101, 102, 103, 104, 100, 101, 102, 103, 104, 100, 101};
  const auto seq = sequences(frames);
  EXPECT_EQ(std::vector<std::uint64_t>(seq.begin(), seq.begin() + 12), expected);
  EXPECT_GE(frames[5].receive_time_ns - frames[0].receive_time_ns, 48'000'000);
  EXPECT_GE(h.tracker().info()["loops"].get<int>(), 2);
}

TEST(AzureKinectJsonTracker, SeekFrameJumpsDuringPlayback) {
  const std::string path = write_file("seek", 1000, 10'000);
  testing::TrackerHarness h(make({{"file", path}}));
  h.start();
  h.collect(3);
  std::string err;
  ASSERT_TRUE(h.tracker().command("seek", {{"frame", 700}}, err)) << err;
  // However many frames played before the seek (a loaded machine batches them), frame 800 follows.
  const std::size_t at = h.await_sequence(800);
  ASSERT_NE(at, SIZE_MAX) << "frame 800 never published";
  ASSERT_GT(at, 0u);
  const auto& frames = h.collect(at + 3);
  ASSERT_LT(at + 2, frames.size());
  EXPECT_EQ(frames[at + 1].sequence, 801u);
  EXPECT_EQ(frames[at + 2].sequence, 802u);
  EXPECT_LT(frames[at - 1].sequence, 200u);  // nothing in between was played
}

TEST(AzureKinectJsonTracker, SeekTimeAndStartTimeCountFromTheFirstFrame) {
  const std::string path = write_file("seektime", 1000, 10'000);
  testing::TrackerHarness h(make({{"file", path}, {"start_time", 1.0}}));
  EXPECT_NEAR(h.tracker().info()["position"].get<double>(), 1.0, 1e-9);
  std::string err;
  ASSERT_TRUE(h.tracker().command("seek", {{"time", 2.505}}, err)) << err;
  EXPECT_NEAR(h.tracker().info()["position"].get<double>(), 2.5, 1e-9);
  h.start();
  const auto& frames = h.collect(2);
  ASSERT_GE(frames.size(), 2u);
  EXPECT_EQ(frames[0].sequence, 350u);
  EXPECT_EQ(frames[1].sequence, 351u);
}

TEST(AzureKinectJsonTracker, PauseRepeatsTheHeldFrameAndResumeContinues) {
  const std::string path = write_file("pause", 1000, 10'000);
  testing::TrackerHarness h(make({{"file", path}}));
  h.start();
  h.collect(3);
  std::string err;
  ASSERT_TRUE(h.tracker().command("pause", {}, err)) << err;
  EXPECT_TRUE(h.tracker().info()["playback"]["paused"].get<bool>());
  std::size_t n = h.frames().size();
  std::uint64_t held = 0;
  for (int tries = 0; tries < 200; ++tries) {
    const auto& f = h.collect(n + 1);
    n = f.size();
    int run = 1;
    for (std::size_t i = f.size() - 1; i > 0 && f[i].sequence == f[i - 1].sequence; --i) ++run;
    if (run >= 5) {
      held = f.back().sequence;
      break;
    }
  }
  ASSERT_GT(held, 0u) << "no repeated frame while paused";
  ASSERT_TRUE(h.tracker().command("resume", {}, err)) << err;
  const auto& f = h.collect(n + 5);
  ASSERT_GE(f.size(), n + 5);
  std::size_t i = n;
  while (i < f.size() && f[i].sequence == held) ++i;
  ASSERT_LT(i + 1, f.size());
  EXPECT_EQ(f[i].sequence, held + 1);
  EXPECT_EQ(f[i + 1].sequence, held + 2);
}

TEST(AzureKinectJsonTracker, PlaybackStatusCountsFromTheFirstTimestamp) {
  // 10 frames 20 ms apart from t = 5 s: 0.2 s long in the file's own time.
  const std::string path = write_file("status", 10, 20'000);
  auto t = make({{"file", path}, {"start_time", 0.1}});
  const json p = t->info()["playback"];
  EXPECT_NEAR(p["position_s"].get<double>(), 0.1, 1e-12);
  EXPECT_NEAR(p["duration_s"].get<double>(), 0.2, 1e-12);
  EXPECT_EQ(p["range_s"].size(), 2u);
  EXPECT_DOUBLE_EQ(p["range_s"][0].get<double>(), 0.0);
  EXPECT_NEAR(p["range_s"][1].get<double>(), 0.2, 1e-12);
  EXPECT_FALSE(p["paused"].get<bool>());
  EXPECT_FALSE(p["ended"].get<bool>());
  EXPECT_DOUBLE_EQ(p["speed"].get<double>(), 1.0);
  EXPECT_TRUE(p["loop"].get<bool>());
}

TEST(AzureKinectJsonTracker, SeekWhilePausedPublishesTheFrameAtThatTimeAndHoldsIt) {
  const std::string path = write_file("pauseseek", 1000, 10'000);
  testing::TrackerHarness h(make({{"file", path}}));
  h.start();
  h.collect(3);
  std::string err;
  ASSERT_TRUE(h.tracker().command("pause", {}, err)) << err;
  ASSERT_TRUE(h.tracker().command("seek", {{"time", 4.005}}, err)) << err;  // between frames 400 and 401
  const std::size_t at = h.await_sequence(500);  // frame 400 has id 500
  ASSERT_NE(at, SIZE_MAX) << "the frame at 4.005 s was never published";
  EXPECT_EQ(h.frames()[at].source_time_ns, (5'000'000 + 400 * 10'000) * 1000ll);  // the device time
  const auto& f = h.collect(at + 4);
  ASSERT_GE(f.size(), at + 4);
  for (std::size_t i = at; i < at + 4; ++i) EXPECT_EQ(f[i].sequence, 500u);
  const json info = h.tracker().info();
  EXPECT_DOUBLE_EQ(info["playback"]["position_s"].get<double>(), 4.005);
  EXPECT_NEAR(info["position"].get<double>(), 4.0, 1e-9);  // the shown frame's time
  EXPECT_EQ(info["frame"].get<int>(), 400);
}

TEST(AzureKinectJsonTracker, InvalidCommandsAreRejectedWithAReason) {
  const std::string path = write_file("cmd", 10, 10'000);
  auto t = make({{"file", path}});
  std::string err;
  EXPECT_FALSE(t->command("seek", {{"frame", 10}}, err));
  EXPECT_NE(err.find("0..9"), std::string::npos) << err;
  EXPECT_FALSE(t->command("seek", {{"time", 5.0}}, err));
  EXPECT_FALSE(t->command("seek", {{"time", -1.0}}, err));
  EXPECT_FALSE(t->command("seek", json::object(), err));
  EXPECT_FALSE(t->command("speed", {{"value", 0}}, err));
  EXPECT_FALSE(t->command("loop", {{"value", 1}}, err));
  EXPECT_FALSE(t->command("rewind", json::object(), err));
  EXPECT_NE(err.find("known: pause, resume, seek, speed, loop"), std::string::npos) << err;
  EXPECT_TRUE(t->command("speed", {{"value", 2.0}}, err));
  EXPECT_DOUBLE_EQ(t->info()["playback"]["speed"].get<double>(), 2.0);
}

TEST(AzureKinectJsonTracker, MultiBodyFramesCarryEveryBodyWithItsId) {
  testing::TrackerHarness h(make({{"file", kData + "/multi_body.json"}, {"loop", false}, {"speed", 10.0}}));
  h.start();
  const auto& frames = h.collect(1000);
  ASSERT_EQ(frames.size(), 45u);
  EXPECT_EQ(frames[0].skeleton_count, 2);
  EXPECT_EQ(frames[10].skeleton_count, 3);
  EXPECT_EQ(frames[30].skeleton_count, 2);
  EXPECT_EQ(frames[10].skeletons[2].source_id, 3u);
  // The third person stands with their back to the camera: yaw 180 on the hips.
  const Eigen::Vector3f facing = frames[10].skeletons[2][core::Joint::Hips].rotation * Eigen::Vector3f::UnitZ();
  EXPECT_LT(facing.z(), -0.99f);
  EXPECT_EQ(frames[0].skeletons[0][core::Joint::Head].confidence, core::Confidence::Medium);
  const json info = h.tracker().info();
  EXPECT_EQ(info["bodies_max"].get<int>(), 3);
  EXPECT_EQ(info["body_ids"].get<int>(), 3);
  EXPECT_EQ(info["k4abt_sdk_version"].get<std::string>(), "1.0.1");
}

TEST(AzureKinectJsonTracker, GrowingBodyIdsPassThroughAsSourceIdsAndEmptyFramesArePublished) {
  testing::TrackerHarness h(make({{"file", kData + "/growing_ids.json"}, {"loop", false}, {"speed", 10.0}}));
  h.start();
  const auto& frames = h.collect(1000);
  ASSERT_EQ(frames.size(), 60u);
  EXPECT_EQ(frames[5].skeleton_count, 0);  // nobody in view: published empty
  std::vector<std::uint64_t> ids;
  for (const auto& f : frames)
    if (f.skeleton_count == 1 && (ids.empty() || ids.back() != f.skeletons[0].source_id))
      ids.push_back(f.skeletons[0].source_id);
  EXPECT_EQ(ids, (std::vector<std::uint64_t>{996, 997, 998, 999, 1000, 1001, 1002, 1003, 1004, 1005}));
  EXPECT_EQ(h.tracker().info()["body_id_max"].get<std::uint64_t>(), 1005u);
}

TEST(AzureKinectJsonTracker, MalformedFramesAreSkippedAndCountedOnce) {
  testing::TrackerHarness h(make({{"file", kData + "/partly_malformed.json"}, {"loop", false}, {"speed", 10.0}}));
  h.start();
  const auto& frames = h.collect(1000);
  EXPECT_EQ(frames.size(), 6u);
  EXPECT_EQ(h.stats().malformed.load(), 6u);
  const json info = h.tracker().info();
  EXPECT_EQ(info["malformed_frames"].get<int>(), 6);
  EXPECT_NE(info["malformed_first"].get<std::string>().find("frames[1]"), std::string::npos);
}

TEST(AzureKinectJsonTracker, WalkFileStaysInFrontOfTheCameraAndComesCloser) {
  testing::TrackerHarness h(make({{"file", kData + "/walk.json"}, {"loop", false}, {"speed", 20.0}}));
  h.start();
  const auto& frames = h.collect(1000);
  ASSERT_EQ(frames.size(), 60u);
  const float z0 = frames.front().skeletons[0][core::Joint::Hips].position.z();
  const float z1 = frames.back().skeletons[0][core::Joint::Hips].position.z();
  EXPECT_NEAR(z0, -3.8f, 0.1f);
  EXPECT_GT(z1, z0 + 1.0f);  // walking towards the camera (hub +Z)
  EXPECT_LT(z1, -1.0f);
  // Walking towards the camera = facing hub +Z: the hips' yaw stays near zero.
  for (const auto& f : frames) {
    const Eigen::Vector3f facing = f.skeletons[0][core::Joint::Hips].rotation * Eigen::Vector3f::UnitZ();
    EXPECT_GT(facing.z(), 0.9f);
  }
}

TEST(AzureKinectJsonTracker, StopsPromptlyWhileWaitingForALateFrame) {
  const std::string path = write_file("gap", 2, 60'000'000);  // a minute between the frames
  testing::TrackerHarness h(make({{"file", path}}));
  h.start();
  ASSERT_EQ(h.collect(1).size(), 1u);
  const auto t0 = std::chrono::steady_clock::now();
  h.stop();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(500));
}

}  // namespace
}  // namespace mh::trackers::azure_kinect_json
