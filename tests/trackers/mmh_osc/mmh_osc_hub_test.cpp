// The mmh-osc tracker served by a real hub, on either network thread (issue 11): the hub
// thread's own epoll loop (default) or one I/O thread. What a sender frame brings comes
// out whole, the hub's latency histogram counts to the send, and 100 idle trackers stop
// promptly.
#include <gtest/gtest.h>

#include <spdlog/sinks/null_sink.h>

#include <chrono>
#include <memory>
#include <random>

#include "core/registry.hpp"
#include "hub/hub.hpp"
#include "net/mmh_protocol.hpp"
#include "net/mmh_test_util.hpp"
#include "support/capture_output.hpp"
#include "support/udp_loopback.hpp"
#include "support/wait.hpp"

void mh_register_tracker_mmh_osc(mh::core::Registry& r);

namespace mh::trackers::mmh_osc {
namespace {

using namespace std::chrono_literals;
namespace mmh = net::mmh;

class HubNetwork : public ::testing::TestWithParam<hub::NetworkThread> {
 protected:
  HubNetwork() {
    mh_register_tracker_mmh_osc(registry_);
    hub::HubOptions options;
    options.network_thread = GetParam();
    hub_ = std::make_unique<hub::Hub>(registry_, options, core::FactoryEnv{},
                                      std::make_shared<spdlog::logger>("t", std::make_shared<spdlog::sinks::null_sink_mt>()));
  }
  void add_tracker(core::TrackerId id) {
    hub::TrackerConfig cfg;
    cfg.id = id;
    cfg.type = "mmh-osc";
    cfg.params = {{"host", "127.0.0.1"}, {"port", 0}};
    hub_->add_tracker(cfg);
  }
  std::uint16_t port_of(core::TrackerId id) {
    const nlohmann::json status = hub_->status();  // a local: the loop must not iterate a dead temporary
    for (const auto& t : status["trackers"])
      if (t["id"].get<int>() == id) return t["info"].value("port", std::uint16_t{0});
    ADD_FAILURE() << "no tracker " << id << " in " << hub_->status().dump();
    return 0;
  }

  core::Registry registry_;
  std::unique_ptr<hub::Hub> hub_;
};

TEST_P(HubNetwork, ASenderFrameComesOutWholeAndTheLatencyCountsToTheSend) {
  auto captured = std::make_shared<testing::Captured>();
  hub_->add_output({"capture", "capture", {}}, std::make_unique<testing::CaptureOutput>(captured));
  hub_->start();
  add_tracker(3);
  const std::uint16_t port = port_of(3);
  ASSERT_NE(port, 0) << hub_->status().dump();
  testing::LoopbackSender tx(port);
  std::mt19937 rng(11);
  char buf[mmh::kDatagramSize];
  for (int frame = 0; frame < 5; ++frame) {
    for (int body = 1; body <= 3; ++body) {
      const core::Skeleton s = testing::random_skeleton(rng);
      tx.send(buf, mmh::encode(s, 1000 + body, s.posture, frame, mmh::QuaternionLayout::Xyzw, buf, sizeof(buf)));
    }
  }
  ASSERT_TRUE(captured->wait([](testing::Captured& c) {
    std::size_t skeletons = 0;
    for (const auto& f : c.frames) skeletons += f.skeleton_count;
    return skeletons == 15;
  }));
  {
    std::lock_guard lock(captured->m);
    for (const auto& f : captured->frames) {
      EXPECT_EQ(f.tracker_id, 3);
      EXPECT_LE(f.sequence, 4u);
    }
  }
  // Counted after the outputs have the frame and the send is flushed: awaited, not raced.
  EXPECT_TRUE(testing::wait_until([&] { return hub_->frames_processed() >= 5 && hub_->latency().count() >= 5; }));
  EXPECT_GT(hub_->latency().percentile(0.5), 0);
  EXPECT_EQ(hub_->status()["trackers"][0]["malformed"], 0);
}

TEST_P(HubNetwork, HundredIdleTrackersStopWithin200ms) {
  hub_->start();
  for (core::TrackerId id = 1; id <= 100; ++id) add_tracker(id);
  const nlohmann::json status = hub_->status();
  ASSERT_EQ(status["trackers"].size(), 100u);
  for (const auto& t : status["trackers"]) ASSERT_EQ(t["state"], "running") << t.dump();
  const auto t0 = std::chrono::steady_clock::now();
  hub_->stop();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 200ms);
}

INSTANTIATE_TEST_SUITE_P(NetworkThread, HubNetwork,
                         ::testing::Values(hub::NetworkThread::Hub, hub::NetworkThread::Io),
                         [](const auto& info) { return info.param == hub::NetworkThread::Hub ? "Hub" : "Io"; });

}  // namespace
}  // namespace mh::trackers::mmh_osc
