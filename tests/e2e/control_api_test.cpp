// motionhub run --http: the recording and calibration capabilities plugged in by the app.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include "e2e/hub_api_fixture.hpp"

namespace {

using namespace std::chrono_literals;
using mh::testing::http;
using nlohmann::json;

class ControlApi : public mh::testing::HubApiTest {};

TEST_F(ControlApi, RecordingStartsStopsAndListsTakes) {
  start("[[tracker]]\nid = 1\ntype = \"synthetic\"\npeople = 1\n", {"--record", (dir.path() / "takes").string()});
  // --record starts recording with the hub; the take opens on the recorder's own thread.
  json st;
  for (int i = 0; i < 200; ++i) {
    st = http(port, "GET", "/api/recording").second;
    if (st.is_array() && st.size() == 1 && st[0]["status"]["recording"].get<bool>()) break;
    std::this_thread::sleep_for(25ms);
  }
  ASSERT_TRUE(st.is_array() && st.size() == 1u) << st.dump();
  EXPECT_TRUE(st[0]["status"]["recording"].get<bool>()) << st.dump();
  auto [c2, stopped] = http(port, "POST", "/api/recording/stop", "{}");
  EXPECT_EQ(c2, 200) << stopped.dump();
  EXPECT_TRUE(stopped["results"][0]["ok"].get<bool>());
  json takes;
  for (int i = 0; i < 200; ++i) {
    takes = http(port, "GET", "/api/recording/takes").second;
    if (takes.contains("takes") && takes["takes"].size() == 1 && !takes["takes"][0].value("recovered", true)) break;
    std::this_thread::sleep_for(25ms);
  }
  ASSERT_EQ(takes["takes"].size(), 1u) << takes.dump();
  EXPECT_FALSE(takes["takes"][0]["recovered"].get<bool>()) << "a stopped take is closed cleanly";
  EXPECT_EQ(http(port, "POST", "/api/recording/start", R"({"name": 5})").first, 400);
  EXPECT_EQ(http(port, "GET", "/api/recording/nope").first, 404);
  EXPECT_EQ(hub->stop(SIGTERM), 0) << hub->log();
}

TEST_F(ControlApi, RecordingWithoutRecorderIsAConflict) {
  start("[[tracker]]\nid = 1\ntype = \"synthetic\"\npeople = 1\n");
  EXPECT_EQ(http(port, "POST", "/api/recording/start", "{}").first, 409);
  EXPECT_EQ(hub->stop(SIGTERM), 0);
}

TEST_F(ControlApi, CalibrationRecoversTheTargetFrameAndApplies) {
  start(R"([[tracker]]
id = 1
type = "synthetic"
people = 1
rate = 60.0
seed = 5
[[tracker]]
id = 2
type = "synthetic"
people = 1
rate = 30.0
seed = 5
noise_position = 0.01
frame_position = [1.0, 0.0, 2.0]
frame_rotation = [0.0, 40.0, 0.0]
)");
  EXPECT_EQ(http(port, "GET", "/api/calibration").first, 404) << "nothing started yet";
  EXPECT_EQ(http(port, "POST", "/api/calibration/start", R"({"reference": 1, "target": 9})").first, 404);
  auto [c1, started] = http(port, "POST", "/api/calibration/start", R"({"reference": 1, "target": 2, "seconds": 4})");
  ASSERT_EQ(c1, 200) << started.dump();
  json progress;
  for (int i = 0; i < 200; ++i) {
    progress = http(port, "GET", "/api/calibration").second;
    if (progress.contains("result")) break;
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_TRUE(progress.contains("result")) << progress.dump();
  auto [c2, applied] = http(port, "POST", "/api/calibration/apply", "{}");
  ASSERT_EQ(c2, 200) << applied.dump();
  EXPECT_TRUE(applied.value("persisted", false)) << applied.dump();
  // Read before anything else happens: the answer comes only once the file is written
  // (not after the debounced write), so killing the hub now loses nothing.
  const std::string saved_text = mh::testing::read_file(dir.path() / "hub.toml");
  const auto t = http(port, "GET", "/api/trackers/2").second["transform"];
  EXPECT_NEAR(t["position"][0].get<double>(), 1.0, 0.02) << t.dump();
  EXPECT_NEAR(t["position"][2].get<double>(), 2.0, 0.02);
  EXPECT_NEAR(t["rotation"][1].get<double>(), 40.0, 0.5);
  EXPECT_EQ(hub->stop(SIGKILL), 128 + SIGKILL);

  const auto saved = toml::parse(saved_text);
  const toml::table* target = nullptr;
  if (const auto* trackers = saved["tracker"].as_array())
    for (const auto& n : *trackers)
      if (const auto* tt = n.as_table(); tt && (*tt)["id"].value<int>() == 2) target = tt;
  ASSERT_NE(target, nullptr) << saved_text;
  const auto saved_t = (*target)["transform"];
  EXPECT_NEAR(saved_t["position"][0].value<double>().value_or(0), 1.0, 0.02) << saved_text;
  EXPECT_NEAR(saved_t["position"][2].value<double>().value_or(0), 2.0, 0.02) << saved_text;
  EXPECT_NEAR(saved_t["rotation"][1].value<double>().value_or(0), 40.0, 0.5) << saved_text;
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "hub.toml.bak")) << "replaced, keeping the previous file";
}

}  // namespace
