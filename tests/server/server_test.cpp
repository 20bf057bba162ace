// Control server over real HTTP on an ephemeral loopback port, with a hub running the
// synthetic tracker: auth, validation, size limits, traversal, CRUD, WebSocket frames.
#include <gtest/gtest.h>

#include <atomic>

#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <mutex>

#include "core/registry.hpp"
#include "hub/hub.hpp"
#include "server/http_util.hpp"
#include "server/live_feed.hpp"
#include "server/server.hpp"
#include "server/http_client.hpp"

namespace {

namespace fs = std::filesystem;
using mh::test::http_request;
using nlohmann::json;

class ServerTest : public ::testing::Test {
 protected:
  void start(mh::server::ServerOptions opts = {}) {
    hub_ = std::make_unique<mh::hub::Hub>(mh::core::builtin_registry(), mh::hub::HubOptions{},
                                          mh::core::FactoryEnv{"", MH_DATA_DIR}, nullptr);
    mh::hub::TrackerConfig t;
    t.id = 5;
    t.type = "synthetic";
    t.params = {{"people", 1}, {"rate", 100.0}, {"seed", 3}};
    hub_->add_tracker(t);
    hub_->start();
    opts.port = 0;
    opts.persist_delay_s = 0.05;
    if (opts.web_root.empty()) opts.web_root = web_root_.string();
    server_ = std::make_unique<mh::server::Server>(*hub_, mh::core::builtin_registry(), opts,
                                                   [this](const mh::server::PersistedState& s) {
                                                     std::lock_guard lock(mutex_);
                                                     persisted_ = s;
                                                     ++persist_count_;
                                                     cv_.notify_all();
                                                   });
    server_->start();
    port_ = server_->port();
  }
  void SetUp() override {
    base_ = fs::temp_directory_path() / ("mh_server_test_" + std::to_string(::getpid()));
    web_root_ = base_ / "dist";
    fs::create_directories(web_root_ / "assets");
    std::ofstream(web_root_ / "index.html") << "<html>console</html>";
    std::ofstream(web_root_ / "assets" / "app.js") << "console.log(1)";
    std::ofstream(base_ / "secret.txt") << "SECRET";
  }
  void TearDown() override {
    if (server_) server_->stop();
    if (hub_) hub_->stop();
    server_.reset();
    hub_.reset();
    fs::remove_all(base_);
  }
  // Waits for the persistence callback to have run `n` times in total.
  bool wait_persisted(int n) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, std::chrono::seconds(5), [&] { return persist_count_ >= n; });
  }

  fs::path base_, web_root_;
  std::unique_ptr<mh::hub::Hub> hub_;
  std::unique_ptr<mh::server::Server> server_;
  std::uint16_t port_ = 0;
  std::mutex mutex_;
  std::condition_variable cv_;
  mh::server::PersistedState persisted_;
  int persist_count_ = 0;
};

bool has_tracker(const json& status, int id) {
  for (const auto& t : status["trackers"])
    if (t["id"] == id) return true;
  return false;
}

TEST_F(ServerTest, StatusListsTheRunningSyntheticTracker) {
  start();
  auto r = http_request(port_, "GET", "/api/status");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.headers["Content-Type"], "application/json");
  const auto st = r.json();
  ASSERT_TRUE(has_tracker(st, 5));
  EXPECT_TRUE(st["running"].get<bool>());
  EXPECT_FALSE(st["server"]["token_required"].get<bool>());
  EXPECT_FALSE(st["server"]["capabilities"]["calibration"].get<bool>());
}

TEST_F(ServerTest, TrackerTypesComeFromTheRegistryWithParamSpecs) {
  start();
  const auto types = http_request(port_, "GET", "/api/tracker-types").json();
  bool found = false;
  for (const auto& t : types["trackers"])
    if (t["id"] == "synthetic") {
      found = true;
      bool people = false;
      for (const auto& p : t["params"]) people |= p["key"] == "people" && p["type"] == "int" && p.contains("max");
      EXPECT_TRUE(people) << t.dump();
    }
  EXPECT_TRUE(found);
  EXPECT_TRUE(types["outputs"].is_array());
}

TEST_F(ServerTest, TokenIsRequiredWhenForcedAndAcceptedAsBearerOrQuery) {
  mh::server::ServerOptions o;
  o.require_token = true;
  start(o);
  ASSERT_TRUE(server_->token_required());
  const auto tok = server_->token();
  ASSERT_EQ(tok.size(), 32u);
  auto r = http_request(port_, "GET", "/api/status");
  EXPECT_EQ(r.status, 401);
  EXPECT_EQ(r.json()["key"], "token");
  EXPECT_EQ(http_request(port_, "GET", "/api/status", "", {{"Authorization", "Bearer wrong"}}).status, 401);
  EXPECT_EQ(http_request(port_, "GET", "/api/status", "", {{"Authorization", "Bearer " + tok}}).status, 200);
  EXPECT_EQ(http_request(port_, "GET", "/api/status?token=" + tok).status, 200);
  EXPECT_EQ(http_request(port_, "DELETE", "/api/trackers/5").status, 401);
  EXPECT_TRUE(hub_->has_tracker(5));
  // The page itself carries no secrets; it asks for the token.
  EXPECT_EQ(http_request(port_, "GET", "/").status, 200);
  EXPECT_NE(server_->url().find("?token=" + tok), std::string::npos);
}

TEST_F(ServerTest, NonLoopbackAddressAlwaysRequiresAToken) {
  mh::server::ServerOptions o;
  o.host = "0.0.0.0";
  start(o);
  EXPECT_TRUE(server_->token_required());
  EXPECT_EQ(http_request(port_, "GET", "/api/status").status, 401);
}

TEST_F(ServerTest, BadJsonIsA400WithTheParserMessage) {
  start();
  auto r = http_request(port_, "POST", "/api/trackers", "{\"type\": \"synthetic\",");
  ASSERT_EQ(r.status, 400);
  EXPECT_NE(r.json()["error"].get<std::string>().find("not valid JSON"), std::string::npos) << r.body;
  r = http_request(port_, "POST", "/api/trackers", "[1,2]");
  EXPECT_EQ(r.status, 400);
}

TEST_F(ServerTest, InvalidValuesNameTheirKey) {
  start();
  auto r = http_request(port_, "POST", "/api/trackers", R"({"type":"synthetic","params":{"people":"two"}})");
  ASSERT_EQ(r.status, 400) << r.body;
  EXPECT_EQ(r.json()["key"], "params.people");
  r = http_request(port_, "POST", "/api/trackers", R"({"type":"no-such-type"})");
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(r.json()["key"], "type");
  r = http_request(port_, "POST", "/api/trackers", R"({"type":"synthetic","colour":"red"})");
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(r.json()["key"], "colour");
  r = http_request(port_, "PATCH", "/api/trackers/5", R"({"transform":{"scale":[1,0,1]}})");
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(r.json()["key"], "transform.scale");
  r = http_request(port_, "PATCH", "/api/trackers/5", R"({"transform":{"position":[1,"x",1]}})");
  EXPECT_EQ(r.json()["key"], "transform.position");
  r = http_request(port_, "POST", "/api/trackers", R"({"type":"synthetic","id":5})");
  EXPECT_EQ(r.status, 409);
  EXPECT_EQ(r.json()["key"], "id");
}

TEST_F(ServerTest, UnknownIdsAndPathsAre404) {
  start();
  EXPECT_EQ(http_request(port_, "GET", "/api/trackers/999").status, 404);
  EXPECT_EQ(http_request(port_, "DELETE", "/api/trackers/999").status, 404);
  EXPECT_EQ(http_request(port_, "PATCH", "/api/trackers/999", R"({"enabled":false})").status, 404);
  EXPECT_EQ(http_request(port_, "POST", "/api/trackers/77/start").status, 404);
  EXPECT_EQ(http_request(port_, "GET", "/api/trackers/abc").status, 404);
  EXPECT_EQ(http_request(port_, "GET", "/api/trackers/99999999999").status, 404);
  EXPECT_EQ(http_request(port_, "DELETE", "/api/outputs/42").status, 404);
  EXPECT_EQ(http_request(port_, "GET", "/api/nothing").status, 404);
  EXPECT_EQ(http_request(port_, "GET", "/no-such-file.js").status, 404);
  EXPECT_EQ(http_request(port_, "PUT", "/api/trackers").status, 405);
}

TEST_F(ServerTest, OversizeBodiesAreRefusedWith413) {
  start();
  const std::string big = "{\"type\":\"synthetic\",\"name\":\"" + std::string(70 * 1024, 'x') + "\"}";
  auto r = http_request(port_, "POST", "/api/trackers", big);
  EXPECT_EQ(r.status, 413) << r.body;
  // The server is still fine afterwards.
  EXPECT_EQ(http_request(port_, "GET", "/api/status").status, 200);
}

TEST_F(ServerTest, BodiesMustBeJsonAndCrossOriginRequestsAreRefused) {
  start();
  EXPECT_EQ(http_request(port_, "POST", "/api/trackers", R"({"type":"synthetic"})", {{"Content-Type", "text/plain"}}).status,
            415);
  EXPECT_EQ(http_request(port_, "POST", "/api/trackers/5/stop", "", {{"Origin", "http://evil.example"}}).status, 403);
  EXPECT_EQ(http_request(port_, "GET", "/api/status", "", {{"Host", "evil.example:8080"}}).status, 403);
  EXPECT_EQ(http_request(port_, "GET", "/api/status", "", {{"Origin", "http://localhost:5173"}}).status, 200);
}

TEST_F(ServerTest, StaticFilesAreServedAndTraversalIsRefused) {
  start();
  auto r = http_request(port_, "GET", "/");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "<html>console</html>");
  EXPECT_EQ(r.headers["Content-Type"], "text/html; charset=utf-8");
  EXPECT_EQ(http_request(port_, "GET", "/assets/app.js").headers["Content-Type"], "text/javascript; charset=utf-8");
  for (const char* attack : {"/../secret.txt", "/%2e%2e/secret.txt", "/assets/../../secret.txt", "/..%2fsecret.txt",
                             "/assets/%2e%2e/%2e%2e/secret.txt", "/..\\secret.txt", "/%00index.html", "//etc/passwd",
                             "/assets/../index.html"}) {
    auto a = http_request(port_, "GET", attack);
    EXPECT_NE(a.status, 200) << attack;
    EXPECT_EQ(a.body.find("SECRET"), std::string::npos) << attack;
  }
  // A symlink inside the root that leads out of it is not followed.
  fs::create_symlink(base_ / "secret.txt", web_root_ / "link.txt");
  EXPECT_EQ(http_request(port_, "GET", "/link.txt").status, 404);
}

TEST_F(ServerTest, AddPatchAndDeleteATrackerShowInStatusAndArePersisted) {
  start();
  auto r = http_request(port_, "POST", "/api/trackers",
                        R"({"type":"synthetic","id":9,"name":"lab","params":{"people":1,"motion":"stand"}})");
  ASSERT_EQ(r.status, 201) << r.body;
  EXPECT_EQ(r.json()["id"], 9);
  EXPECT_TRUE(has_tracker(http_request(port_, "GET", "/api/status").json(), 9));
  ASSERT_TRUE(wait_persisted(1));

  r = http_request(port_, "PATCH", "/api/trackers/9", R"({"transform":{"position":[1.5,0,-2]}})");
  ASSERT_EQ(r.status, 200) << r.body;
  auto t = http_request(port_, "GET", "/api/trackers/9").json();
  EXPECT_EQ(t["transform"]["position"], json::array({1.5, 0.0, -2.0}));
  EXPECT_EQ(t["transform"]["scale"], json::array({1.0, 1.0, 1.0}));  // untouched keys stay

  r = http_request(port_, "PATCH", "/api/trackers/9", R"({"name":"renamed","params":{"people":2}})");
  ASSERT_EQ(r.status, 200) << r.body;
  t = http_request(port_, "GET", "/api/trackers/9").json();
  EXPECT_EQ(t["name"], "renamed");
  EXPECT_EQ(t["params"]["people"], 2);
  EXPECT_EQ(t["params"]["motion"], "stand");
  EXPECT_EQ(t["transform"]["position"][0], 1.5);

  r = http_request(port_, "PATCH", "/api/trackers/9", R"({"enabled":false})");
  EXPECT_EQ(r.json()["enabled"], false);
  ASSERT_TRUE(wait_persisted(persist_count_ + 1));
  {
    std::lock_guard lock(mutex_);
    bool seen = false;
    for (const auto& c : persisted_.trackers)
      if (c.id == 9) seen = c.name == "renamed" && !c.enabled;
    EXPECT_TRUE(seen);
    for (const auto& o : persisted_.outputs) EXPECT_NE(o.type, mh::server::kLiveFeedType);
  }

  EXPECT_EQ(http_request(port_, "POST", "/api/trackers/9/stop").status, 200);
  EXPECT_EQ(http_request(port_, "GET", "/api/trackers/9").json()["status"]["state"], "stopped");
  EXPECT_EQ(http_request(port_, "POST", "/api/trackers/9/start").status, 200);
  EXPECT_EQ(http_request(port_, "POST", "/api/trackers/9/command", R"({"name":"warp"})").status, 400);

  EXPECT_EQ(http_request(port_, "DELETE", "/api/trackers/9").status, 200);
  EXPECT_FALSE(has_tracker(http_request(port_, "GET", "/api/status").json(), 9));
}

TEST_F(ServerTest, OutputsListTheFeedWhichCannotBeRemoved) {
  start();
  const auto outs = http_request(port_, "GET", "/api/outputs").json();
  ASSERT_EQ(outs.size(), 1u);
  EXPECT_EQ(outs[0]["type"], mh::server::kLiveFeedType);
  EXPECT_EQ(http_request(port_, "DELETE", "/api/outputs/0").status, 409);
  auto r = http_request(port_, "POST", "/api/outputs", R"({"type":"mmh-osc","params":{"port":"x"}})");
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(r.json()["key"], "params.port");
  r = http_request(port_, "POST", "/api/outputs", R"({"type":"mmh-osc","params":{"host":"127.0.0.1","port":47999}})");
  ASSERT_EQ(r.status, 201) << r.body;
  EXPECT_EQ(http_request(port_, "GET", "/api/outputs").json().size(), 2u);
  EXPECT_EQ(http_request(port_, "DELETE", "/api/outputs/1").status, 200);
}

TEST_F(ServerTest, CapabilitiesAnswer501UntilAHandlerIsPluggedIn) {
  start();
  auto r = http_request(port_, "POST", "/api/calibration/start", "{}");
  EXPECT_EQ(r.status, 501);
  EXPECT_EQ(r.json()["capability"], "calibration");
  EXPECT_EQ(http_request(port_, "GET", "/api/recording/takes").status, 501);
  EXPECT_EQ(http_request(port_, "GET", "/api/capabilities").json()["playback"], false);
}

TEST_F(ServerTest, PluggedInCapabilityGetsItsSubpathAndBody) {
  hub_ = nullptr;
  mh::server::ServerOptions o;
  // set_capability must come before start(): build the server by hand.
  hub_ = std::make_unique<mh::hub::Hub>(mh::core::builtin_registry(), mh::hub::HubOptions{},
                                        mh::core::FactoryEnv{"", MH_DATA_DIR}, nullptr);
  hub_->start();
  o.port = 0;
  server_ = std::make_unique<mh::server::Server>(*hub_, mh::core::builtin_registry(), o);
  server_->set_capability("recording", [](const mh::server::ApiRequest& req, const std::string& sub, const json& body) {
    return mh::server::ApiResponse{200, {{"sub", sub}, {"method", req.method}, {"body", body}}};
  });
  server_->start();
  auto r = http_request(server_->port(), "POST", "/api/recording/takes/3", R"({"x":1})");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.json()["sub"], "takes/3");
  EXPECT_EQ(r.json()["body"]["x"], 1);
  EXPECT_EQ(http_request(server_->port(), "GET", "/api/capabilities").json()["recording"], true);
}

TEST_F(ServerTest, WebSocketReceivesHelloThenFramesOfTheSyntheticTracker) {
  start();
  namespace beast = boost::beast;
  boost::asio::io_context ioc;
  beast::websocket::stream<beast::tcp_stream> ws(ioc);
  beast::get_lowest_layer(ws).connect({boost::asio::ip::make_address("127.0.0.1"), port_});
  beast::get_lowest_layer(ws).expires_after(std::chrono::seconds(10));
  ws.handshake("127.0.0.1:" + std::to_string(port_), "/ws?rate=50");
  bool hello = false, frames = false, status = false;
  for (int i = 0; i < 200 && !(frames && status); ++i) {
    beast::flat_buffer buf;
    ws.read(buf);
    const auto m = json::parse(beast::buffers_to_string(buf.data()));
    if (m["type"] == "hello") hello = true;
    if (m["type"] == "status") status = true;
    if (m["type"] == "frames") {
      for (const auto& t : m["trackers"])
        if (t["id"] == 5 && !t["skeletons"].empty()) {
          EXPECT_EQ(t["skeletons"][0]["joints"].size(), 21u * 4u);
          frames = true;
        }
    }
  }
  EXPECT_TRUE(hello);
  EXPECT_TRUE(frames);
  EXPECT_TRUE(status);
}

TEST_F(ServerTest, WebSocketPushesCalibrationProgressWhileCollectingAndTheResultOnce) {
  hub_ = std::make_unique<mh::hub::Hub>(mh::core::builtin_registry(), mh::hub::HubOptions{},
                                        mh::core::FactoryEnv{"", MH_DATA_DIR}, nullptr);
  hub_->start();
  mh::server::ServerOptions o;
  o.port = 0;
  o.status_interval_s = 0.05;
  server_ = std::make_unique<mh::server::Server>(*hub_, mh::core::builtin_registry(), o);
  // A calibration that collects for three status ticks, then reports its result.
  auto polls = std::make_shared<std::atomic<int>>(0);
  server_->set_capability("calibration", [polls](const mh::server::ApiRequest&, const std::string&, const json&) {
    const int n = ++*polls;
    json j = {{"collecting", n <= 3}, {"fraction", std::min(1.0, n / 3.0)}};
    if (n > 3) j["result"] = {{"solved", true}};
    return mh::server::ApiResponse{200, j};
  });
  server_->start();
  namespace beast = boost::beast;
  boost::asio::io_context ioc;
  beast::websocket::stream<beast::tcp_stream> ws(ioc);
  beast::get_lowest_layer(ws).connect({boost::asio::ip::make_address("127.0.0.1"), server_->port()});
  beast::get_lowest_layer(ws).expires_after(std::chrono::seconds(10));
  ws.handshake("127.0.0.1:" + std::to_string(server_->port()), "/ws?rate=0");
  int collecting = 0, results = 0, statuses_after_result = 0;
  while (statuses_after_result < 5) {  // five ticks after the result: no more calibration events
    beast::flat_buffer buf;
    ws.read(buf);
    const auto m = json::parse(beast::buffers_to_string(buf.data()));
    if (m["type"] == "calibration") {
      EXPECT_EQ(results, 0) << "nothing after the final result";
      if (m["calibration"]["collecting"] == true) ++collecting;
      else if (m["calibration"].contains("result")) ++results;
    }
    if (m["type"] == "status" && results > 0) ++statuses_after_result;
  }
  EXPECT_GE(collecting, 1);
  EXPECT_LE(collecting, 3);
  EXPECT_EQ(results, 1);
}

TEST_F(ServerTest, WebSocketNeedsTheTokenWhenRequired) {
  mh::server::ServerOptions o;
  o.require_token = true;
  start(o);
  namespace beast = boost::beast;
  boost::asio::io_context ioc;
  beast::websocket::stream<beast::tcp_stream> ws(ioc);
  beast::get_lowest_layer(ws).connect({boost::asio::ip::make_address("127.0.0.1"), port_});
  beast::websocket::response_type res;
  beast::error_code ec;
  ws.handshake(res, "127.0.0.1", "/ws", ec);
  EXPECT_EQ(ec, beast::websocket::error::upgrade_declined);
  // The same upgrade by hand, to see the answer itself.
  const auto raw = http_request(port_, "GET", "/ws", "",
                                {{"Connection", "Upgrade"}, {"Upgrade", "websocket"}, {"Sec-WebSocket-Version", "13"},
                                 {"Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="}});
  EXPECT_EQ(raw.status, 401);
  EXPECT_EQ(raw.json()["key"], "token");

  beast::websocket::stream<beast::tcp_stream> ok(ioc);
  beast::get_lowest_layer(ok).connect({boost::asio::ip::make_address("127.0.0.1"), port_});
  ok.handshake("127.0.0.1", "/ws?token=" + server_->token());
  beast::flat_buffer buf;
  ok.read(buf);
  EXPECT_EQ(json::parse(beast::buffers_to_string(buf.data()))["type"], "hello");
}

}  // namespace
