// motionhub run --http: the playback capability (/api/playback) on a BVH source and on a
// recorded take of two trackers, with bad input and unknown trackers.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "e2e/hub_api_fixture.hpp"

namespace {

using namespace std::chrono_literals;
using mh::testing::await_true;
using mh::testing::http;
using nlohmann::json;

class PlaybackApi : public mh::testing::HubApiTest {
 protected:
  // The playback state of tracker `id` as GET /api/playback reports it (null if absent).
  json playback(int id) {
    const auto [code, body] = http(port, "GET", "/api/playback");
    if (code != 200 || !body.contains("trackers")) return json();
    for (const auto& t : body["trackers"])
      if (t["id"] == id) return t["playback"];
    return json();
  }
  double position(int id) {
    const auto p = playback(id);
    return p.is_object() ? p["position_s"].get<double>() : -1.0;
  }
  std::pair<int, json> post(const std::string& what, const std::string& body) {
    return http(port, "POST", "/api/playback/" + what, body);
  }
};

const std::string kBvhConfig = std::string(R"([[tracker]]
id = 1
type = "bvh"
file = ")") + MH_DATA_DIR + R"(/cmu_01_01.bvh"
scale = 0.056444
loop = true
[[tracker]]
id = 2
type = "synthetic"
people = 1
)";

TEST_F(PlaybackApi, BvhSourcePausesSeeksPlaysLoopsAndChangesSpeed) {
  start(kBvhConfig);
  EXPECT_TRUE(http(port, "GET", "/api/status").second["server"]["capabilities"]["playback"].get<bool>());
  ASSERT_TRUE(await_true([&] { return playback(1).is_object(); })) << http(port, "GET", "/api/playback").second.dump();
  const auto listed = http(port, "GET", "/api/playback").second["trackers"];
  ASSERT_EQ(listed.size(), 1u) << "only the bvh tracker is a playback source: " << listed.dump();
  const json p0 = listed[0]["playback"];
  const double duration = p0["duration_s"].get<double>();
  EXPECT_GT(duration, 5.0) << p0.dump();
  EXPECT_EQ(p0["range_s"].size(), 2u);

  // Pause: the position stops.
  auto [c1, paused] = post("pause", "{}");
  ASSERT_EQ(c1, 200) << paused.dump();
  EXPECT_TRUE(paused["trackers"][0]["playback"]["paused"].get<bool>()) << paused.dump();
  const double held = position(1);
  std::this_thread::sleep_for(300ms);  // the absence of motion can only be seen over time
  EXPECT_NEAR(position(1), held, 1e-9) << "paused playback does not move";

  // Seek by time and by fraction of the range, while paused: the position is where asked
  // (to one BVH frame, 1/120 s) and stays there.
  auto [c2, sought] = post("seek", R"({"time": 2.0})");
  ASSERT_EQ(c2, 200) << sought.dump();
  ASSERT_TRUE(await_true([&] { return std::abs(position(1) - 2.0) < 0.01; })) << playback(1).dump();
  const double mid = p0["range_s"][0].get<double>() + 0.5 * (p0["range_s"][1].get<double>() - p0["range_s"][0].get<double>());
  EXPECT_EQ(post("seek", R"({"fraction": 0.5, "tracker": 1})").first, 200);
  ASSERT_TRUE(await_true([&] { return std::abs(position(1) - mid) < 0.01; })) << playback(1).dump();
  EXPECT_TRUE(playback(1)["paused"].get<bool>()) << "a seek keeps the transport paused";

  // Play: it moves on from the sought point.
  auto [c3, played] = post("play", "{}");
  ASSERT_EQ(c3, 200) << played.dump();
  EXPECT_FALSE(played["trackers"][0]["playback"]["paused"].get<bool>());
  EXPECT_TRUE(await_true([&] { return position(1) > mid + 0.2; })) << playback(1).dump();

  // Speed and loop are reported back.
  auto [c4, fast] = post("speed", R"({"speed": 2.5})");
  ASSERT_EQ(c4, 200) << fast.dump();
  EXPECT_DOUBLE_EQ(playback(1)["speed"].get<double>(), 2.5);
  EXPECT_EQ(post("loop", R"({"loop": false})").first, 200);
  EXPECT_FALSE(playback(1)["loop"].get<bool>());
  EXPECT_EQ(post("loop", R"({"loop": true, "tracker": 1})").first, 200);
  EXPECT_TRUE(playback(1)["loop"].get<bool>());
  EXPECT_EQ(hub->stop(SIGTERM), 0) << hub->log();
  // The transport is run-time state: the hub (which writes a pending change when it stops)
  // never replaced its config file.
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "hub.toml.bak"));
}

TEST_F(PlaybackApi, BadInputAndUnknownTrackersAreRefusedWithTheKey) {
  start(kBvhConfig);
  ASSERT_TRUE(await_true([&] { return playback(1).is_object(); }));
  const double before = position(1);
  struct Case {
    const char* what;
    const char* body;
    int status;
    const char* key;
  };
  const Case cases[] = {
      {"seek", "{}", 400, "time"},
      {"seek", R"({"time": "soon"})", 400, "time"},
      {"seek", R"({"time": 1.0, "fraction": 0.5})", 400, "fraction"},
      {"seek", R"({"fraction": 1.5})", 400, "fraction"},
      {"seek", R"({"time": 100000})", 400, "time"},
      {"seek", R"({"time": -1})", 400, "time"},
      {"speed", R"({"speed": 0})", 400, "speed"},
      {"speed", R"({"speed": "fast"})", 400, "speed"},
      {"speed", "{}", 400, "speed"},
      {"loop", R"({"loop": 1})", 400, "loop"},
      {"play", R"({"rewind": true})", 400, "rewind"},
      {"play", R"({"tracker": "one"})", 400, "tracker"},
      {"pause", R"({"tracker": 99})", 404, "tracker"},
      {"pause", R"({"tracker": 2})", 404, "tracker"},  // synthetic: not a playback source
      {"seek", R"({"tracker": 5000, "time": 1})", 404, "tracker"},
  };
  for (const auto& c : cases) {
    const auto [code, body] = post(c.what, c.body);
    EXPECT_EQ(code, c.status) << c.what << " " << c.body << " -> " << body.dump();
    EXPECT_EQ(body.value("key", ""), c.key) << c.what << " " << c.body << " -> " << body.dump();
    EXPECT_FALSE(body.value("error", "").empty()) << body.dump();
  }
  EXPECT_EQ(post("seek", "{not json").first, 400);
  EXPECT_EQ(post("rewind", "{}").first, 404);
  EXPECT_EQ(http(port, "GET", "/api/playback/nope").first, 404);
  EXPECT_EQ(http(port, "DELETE", "/api/playback").first, 404);
  // None of it stopped the source.
  EXPECT_FALSE(playback(1)["paused"].get<bool>());
  EXPECT_TRUE(await_true([&] { return position(1) != before; })) << playback(1).dump();
  EXPECT_EQ(hub->stop(SIGTERM), 0) << hub->log();
}

TEST_F(PlaybackApi, WithoutPlaybackSourceTransportIsAConflict) {
  start("[[tracker]]\nid = 1\ntype = \"synthetic\"\npeople = 1\n");
  const auto [code, list] = http(port, "GET", "/api/playback");
  EXPECT_EQ(code, 200);
  EXPECT_EQ(list["trackers"].size(), 0u) << list.dump();
  for (const char* what : {"play", "pause"}) EXPECT_EQ(post(what, "{}").first, 409) << what;
  EXPECT_EQ(post("seek", R"({"time": 1})").first, 409);
  EXPECT_EQ(hub->stop(SIGTERM), 0);
}

// A take of two trackers, replayed by two take trackers: without "tracker" the transport
// moves both together (they share the take's clock).
TEST_F(PlaybackApi, TakeOfTwoTrackersMovesTogether) {
  const auto takes = dir.path() / "takes";
  start("[[tracker]]\nid = 1\ntype = \"synthetic\"\npeople = 1\nseed = 3\n"
        "[[tracker]]\nid = 2\ntype = \"synthetic\"\npeople = 2\nseed = 4\n",
        {"--record", takes.string()});
  // Two seconds of take: await the recorder's frame count rather than sleeping on it.
  ASSERT_TRUE(await_true([&] {
    const auto st = http(port, "GET", "/api/recording").second;
    return st.is_array() && st.size() == 1 && st[0]["status"]["take_seconds"].get<double>() > 2.5;
  }, 15s));
  ASSERT_EQ(http(port, "POST", "/api/recording/stop", "{}").first, 200);
  ASSERT_EQ(hub->stop(SIGTERM), 0) << hub->log();
  std::filesystem::path take;
  for (const auto& e : std::filesystem::directory_iterator(takes))
    if (e.path().extension() == ".mhtake") take = e.path();
  ASSERT_FALSE(take.empty()) << "a take was written";

  hub.reset();
  start("[[tracker]]\nid = 1\ntype = \"take\"\nfile = \"" + take.string() + "\"\nloop = true\n"
        "[[tracker]]\nid = 2\ntype = \"take\"\nfile = \"" + take.string() + "\"\nloop = true\n");
  ASSERT_TRUE(await_true([&] { return playback(1).is_object() && playback(2).is_object(); }))
      << http(port, "GET", "/api/status").second.dump();
  EXPECT_EQ(post("pause", "{}").first, 200);
  auto [code, sought] = post("seek", R"({"time": 1.0})");
  ASSERT_EQ(code, 200) << sought.dump();
  ASSERT_EQ(sought["trackers"].size(), 2u) << sought.dump();
  for (int id : {1, 2}) {
    const auto p = playback(id);
    EXPECT_TRUE(p["paused"].get<bool>()) << id << " " << p.dump();
    EXPECT_NEAR(p["position_s"].get<double>(), 1.0, 0.05) << id << " " << p.dump();
  }
  EXPECT_EQ(post("speed", R"({"speed": 0.5})").first, 200);
  EXPECT_EQ(post("play", "{}").first, 200);
  ASSERT_TRUE(await_true([&] { return position(1) > 1.2; })) << playback(1).dump();
  for (int id : {1, 2}) {
    const auto p = playback(id);
    EXPECT_FALSE(p["paused"].get<bool>()) << id;
    EXPECT_DOUBLE_EQ(p["speed"].get<double>(), 0.5) << id;
  }
  // One clock: the two report the same position, to the time between the two reads.
  EXPECT_NEAR(position(1), position(2), 0.1);
  EXPECT_EQ(hub->stop(SIGTERM), 0) << hub->log();
}

}  // namespace
