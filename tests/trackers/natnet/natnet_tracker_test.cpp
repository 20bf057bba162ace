// The natnet tracker over loopback against a fake Motive built from the project's own
// encoder (the emulator's packet builder): connect and version negotiation, model
// definitions, skeleton round trip within 1 mm, rigid bodies as joints, gaps, malformed
// input, re-requests for unknown skeletons, forced versions, config errors.
#include "trackers/natnet/natnet_tracker.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <mutex>
#include <thread>

#include <spdlog/sinks/null_sink.h>

#include "core/body_model.hpp"
#include "core/event_loop.hpp"
#include "core/registry.hpp"
#include "core/spsc_ring.hpp"
#include "support/loop_served_tracker.hpp"
#include "support/tracker_harness.hpp"
#include "support/udp_loopback.hpp"
#include "trackers/natnet/natnet_encoder.hpp"

void mh_register_tracker_natnet(mh::core::Registry& r);

namespace mh::trackers::natnet {
namespace {

using namespace std::chrono_literals;
using core::Joint;

// A NatNet server on an ephemeral loopback port: answers the command channel with
// natnet_encoder's respond() and sends frames to the tracker's data port (unicast).
class FakeMotive {
 public:
  explicit FakeMotive(Version v, std::string_view app = "Motive") : model_(std::make_unique<ModelDef>()) {
    net::BindOptions b;
    b.address = "127.0.0.1";
    socket_ = net::UdpSocket::bind_receiver(b);
    std::memcpy(state_.info.app_name.data(), app.data(), std::min(app.size(), kSenderNameSize));
    state_.info.app_version = {3, 1, 0, 0};
    state_.info.natnet_version = v;
    state_.info.data_port = 1511;
    state_.info.multicast = false;
    state_.version = v;
    state_.model = model_.get();
    thread_ = std::jthread([this](std::stop_token st) { serve(st); });
  }
  ~FakeMotive() {
    thread_.request_stop();
    thread_.join();
  }
  std::uint16_t port() const { return socket_.local_endpoint().port; }
  Version version() const { return state_.version; }

  void set_model(const ModelDef& m) {
    std::lock_guard lock(mutex_);
    *model_ = m;
  }
  int model_requests() const { return model_requests_.load(); }
  int connects() const { return connects_.load(); }

  void send(const std::uint8_t* p, std::size_t n, std::uint16_t to_port) {
    const net::Endpoint to{0x7f000001, to_port};
    ASSERT_EQ(socket_.send_to(p, n, to).status, net::SendStatus::Ok);
  }
  void send_frame(const FrameOfData& f, std::uint16_t to_port) {
    std::vector<std::uint8_t> buf(kMaxPacketSize);
    const auto n = encode_frame(f, state_.version, buf.data(), buf.size());
    ASSERT_GT(n, 0u);
    send(buf.data(), n, to_port);
  }

 private:
  void serve(const std::stop_token& st) {
    std::vector<std::uint8_t> in(kMaxPacketSize), out(kMaxPacketSize);
    while (!st.stop_requested()) {
      const auto r = socket_.recv(in.data(), in.size(), 20ms);
      if (r.status != net::RecvStatus::Ok) continue;
      Header h;
      if (read_header(in.data(), r.size, h)) {
        if (h.id == static_cast<std::uint16_t>(MessageId::RequestModelDef)) ++model_requests_;
        if (h.id == static_cast<std::uint16_t>(MessageId::Connect)) ++connects_;
      }
      std::lock_guard lock(mutex_);
      const auto n = respond(in.data(), r.size, state_, 0, out.data(), out.size());
      if (n) (void)socket_.send_to(out.data(), n, r.from);
    }
  }

  net::UdpSocket socket_;
  ServerState state_;
  std::unique_ptr<ModelDef> model_;
  std::mutex mutex_;
  std::atomic<int> model_requests_{0}, connects_{0};
  std::jthread thread_;
};

std::unique_ptr<core::Tracker> make_tracker(nlohmann::json values) {
  core::Registry r;
  mh_register_tracker_natnet(r);
  const core::TrackerType* type = r.trackers.find("natnet");
  EXPECT_NE(type, nullptr);
  values.emplace("server_address", "127.0.0.1");
  values.emplace("connection", "unicast");
  values.emplace("local_address", "127.0.0.1");
  values.emplace("data_port", 0);  // ephemeral: tests run in parallel
  const auto err = core::validate_params(type->params, values);
  EXPECT_FALSE(err) << (err ? err->key + ": " + err->message : "");
  return type->create(core::Params(values), core::FactoryEnv{});
}

std::uint16_t data_port(core::Tracker& t) { return static_cast<NatNetTracker&>(t).data_endpoint().port; }

// Waits for a condition the tracker thread makes true (polled: the tracker has no event
// for it), failing after `timeout`.
template <typename Pred>
bool await(Pred pred, std::chrono::milliseconds timeout = 5s) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(2ms);
  }
  return true;
}

struct People {
  core::BodyDimensions dims[2] = {core::BodyDimensions::from_height(1.8f), core::BodyDimensions::from_height(1.6f)};
  std::unique_ptr<ModelDef> model = std::make_unique<ModelDef>();

  explicit People(UpAxis up = UpAxis::Y, int count = 2) {
    model->skeleton_count = static_cast<std::uint16_t>(count);
    for (int i = 0; i < count; ++i) {
      const auto ref = core::forward_kinematics(dims[i], core::poses::tpose(dims[i]));
      make_motive_skeleton(i == 0 ? "Actor1" : "Actor2", i + 1, true, ref, up, model->skeletons[i]);
    }
    model->rigid_body_count = 1;
    set_name(model->rigid_bodies[0].name, "HeadRig");
    model->rigid_bodies[0].id = 40;
  }
  core::Skeleton pose(int person, int k) const {
    const auto& d = dims[person];
    const auto p = core::poses::placed(core::poses::walk(d, 0.05f * static_cast<float>(k) + 0.3f * person),
                                       0.4f * static_cast<float>(person) + 0.01f * static_cast<float>(k),
                                       {person * 1.5f, 0, 0.02f * static_cast<float>(k)});
    return core::forward_kinematics(d, p);
  }
  std::unique_ptr<FrameOfData> frame(int k, BoneCoordinates coords, UpAxis up, int count = 2) const {
    auto f = std::make_unique<FrameOfData>();
    f->frame_number = 1000 + k;
    f->timestamp = 10.0 + k / 120.0;
    f->skeleton_count = count;
    for (int i = 0; i < count; ++i) from_hub(pose(i, k), model->skeletons[i], coords, up, f->skeletons[i]);
    return f;
  }
};

// The setup most tests share: a FakeMotive serving `model` and a natnet tracker pointed at
// its command port (`config` plus command_port), run in a harness. start() starts it and
// returns whether the tracker got the model definitions.
struct SessionOptions {
  Version version{3, 1, 0, 0};
  core::TrackerId id = 1;  // the harness's tracker id
  std::string_view app = "Motive";
};
class Session {
 public:
  Session(const ModelDef& model, nlohmann::json config, SessionOptions o = {})
      : motive(o.version, o.app), h(connect(model, std::move(config)), o.id) {}

  [[nodiscard]] bool start() {
    h.start();
    return await([&] { return tracker->info()["model_received"].get<bool>(); });
  }

  FakeMotive motive;
  NatNetTracker* tracker = nullptr;  // owned by h
  std::uint16_t port = 0;            // the tracker's data port
  testing::TrackerHarness h;

 private:
  // Runs while h is being built: motive, tracker and port are already initialised.
  std::unique_ptr<core::Tracker> connect(const ModelDef& model, nlohmann::json config) {
    motive.set_model(model);
    config.emplace("command_port", motive.port());
    auto t = make_tracker(std::move(config));
    tracker = static_cast<NatNetTracker*>(t.get());
    port = data_port(*t);
    return t;
  }
};

void expect_matches(const core::Skeleton& got, const core::Skeleton& want) {
  for (std::size_t j = 0; j < core::kJointCount; ++j) {
    EXPECT_LT((got.joints[j].position - want.joints[j].position).norm(), 0.001) << core::kJoints[j].name;
    EXPECT_LT(got.joints[j].rotation.angularDistance(want.joints[j].rotation), 1e-3) << core::kJoints[j].name;
    EXPECT_EQ(got.joints[j].confidence, core::Confidence::High) << core::kJoints[j].name;
  }
}

struct RoundTripCase {
  Version version;
  BoneCoordinates coords;
  UpAxis up;
};
class NatNetTrackerRoundTrip : public ::testing::TestWithParam<RoundTripCase> {};

TEST_P(NatNetTrackerRoundTrip, EmulatedSkeletonsArriveWithin1mm) {
  const auto c = GetParam();
  People people(c.up);
  Session s(*people.model,
            {{"bone_coordinates", c.coords == BoneCoordinates::Local ? "local" : "global"},
             {"up_axis", c.up == UpAxis::Y ? "y" : "z"}},
            {.version = c.version, .id = 3});
  ASSERT_TRUE(s.start()) << s.tracker->info().dump();
  constexpr int kFrames = 20;
  for (int k = 0; k < kFrames; ++k) s.motive.send_frame(*people.frame(k, c.coords, c.up), s.port);
  const auto& frames = s.h.collect(kFrames);
  ASSERT_EQ(frames.size(), static_cast<std::size_t>(kFrames));
  for (int k = 0; k < kFrames; ++k) {
    const auto& f = frames[k];
    EXPECT_EQ(f.sequence, 1000u + k);
    EXPECT_EQ(f.tracker_id, 3);
    // Frames carry a timestamp from 2.6 (a float until 2.7).
    if (c.version.at_least(2, 7))
      EXPECT_NEAR(static_cast<double>(f.source_time_ns), (10.0 + k / 120.0) * 1e9, 1.0);
    else if (!c.version.at_least(2, 6))
      EXPECT_EQ(f.source_time_ns, core::kNoTime);
    ASSERT_EQ(f.skeleton_count, 2);
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(f.skeletons[i].source_id, static_cast<std::uint64_t>(i + 1));
      expect_matches(f.skeletons[i], people.pose(i, k));
    }
  }
  EXPECT_EQ(s.h.stats().malformed.load(), 0u);
  EXPECT_EQ(s.h.stats().gaps.load(), 0u);
  const auto info = s.tracker->info();
  EXPECT_EQ(info["server_info"]["app"], "Motive");
  EXPECT_EQ(info["data_version"], fmt::format("{}.{}.0.0", c.version.major, c.version.minor));
  ASSERT_EQ(info["model"]["skeletons"].size(), 2u);
  EXPECT_EQ(info["model"]["skeletons"][0]["name"], "Actor1");
  EXPECT_EQ(info["model"]["skeletons"][0]["mapped_joints"], 21);
  EXPECT_EQ(info["model"]["rigid_bodies"][0]["name"], "HeadRig");
  EXPECT_EQ(info["skeletons_seen"], 2);
}

INSTANTIATE_TEST_SUITE_P(
    Versions, NatNetTrackerRoundTrip,
    ::testing::Values(RoundTripCase{{3, 1, 0, 0}, BoneCoordinates::Local, UpAxis::Y},
                      RoundTripCase{{2, 9, 0, 0}, BoneCoordinates::Local, UpAxis::Y},
                      RoundTripCase{{2, 5, 0, 0}, BoneCoordinates::Local, UpAxis::Y},
                      RoundTripCase{{4, 1, 0, 0}, BoneCoordinates::Local, UpAxis::Y},
                      RoundTripCase{{3, 0, 0, 0}, BoneCoordinates::Global, UpAxis::Y},
                      RoundTripCase{{3, 1, 0, 0}, BoneCoordinates::Local, UpAxis::Z}),
    [](const auto& info) {
      const auto& c = info.param;
      return "v" + std::to_string(c.version.major) + "_" + std::to_string(c.version.minor) +
             (c.coords == BoneCoordinates::Local ? "_local" : "_global") + (c.up == UpAxis::Y ? "_yup" : "_zup");
    });

TEST(NatNetTracker, RigidBodyStandsInForHeadInItsOwnSkeleton) {
  People people(UpAxis::Y, 0);
  Session s(*people.model, {{"rigid_bodies", {{"HeadRig", "HEAD"}}}});
  ASSERT_TRUE(s.start());
  auto f = std::make_unique<FrameOfData>();
  f->frame_number = 5;
  f->rigid_body_count = 2;
  f->rigid_bodies[0] = {.id = 41, .position = {9, 9, 9}};  // not mapped
  const float c = std::sqrt(0.5f);  // cos(45 deg): 90 degrees about y
  f->rigid_bodies[1] = {.id = 40, .position = {0.1f, 1.7f, 0.2f}, .rotation = {0, c, 0, c}, .params = 1};
  s.motive.send_frame(*f, s.port);
  f->frame_number = 6;
  f->rigid_bodies[1].tracking_valid = false;
  s.motive.send_frame(*f, s.port);
  const auto& frames = s.h.collect(2);
  ASSERT_EQ(frames.size(), 2u);
  ASSERT_EQ(frames[0].skeleton_count, 1);
  const auto& sk = frames[0].skeletons[0];
  EXPECT_EQ(sk.source_id, kRigidBodySkeletonId);
  EXPECT_EQ(sk[Joint::Head].confidence, core::Confidence::High);
  EXPECT_LT((sk[Joint::Head].position - Eigen::Vector3f(0.1f, 1.7f, 0.2f)).norm(), 1e-6);
  EXPECT_LT(sk[Joint::Head].rotation.angularDistance(Eigen::Quaternionf(c, 0, c, 0)), 1e-6);
  EXPECT_EQ(sk[Joint::Hips].confidence, core::Confidence::None);
  ASSERT_EQ(frames[1].skeleton_count, 1);
  EXPECT_EQ(frames[1].skeletons[0][Joint::Head].confidence, core::Confidence::None);
}

TEST(NatNetTracker, RigidBodyReplacesAJointOfTheNamedSkeleton) {
  People people;
  Session s(*people.model, {{"rigid_bodies", {{"40", "HAND_R"}}}, {"rigid_body_skeleton", "Actor2"}});
  ASSERT_TRUE(s.start());
  auto f = people.frame(0, BoneCoordinates::Local, UpAxis::Y);
  f->rigid_body_count = 1;
  f->rigid_bodies[0] = {.id = 40, .position = {0.5f, 1.0f, 0.5f}, .params = 1};
  s.motive.send_frame(*f, s.port);
  const auto& frames = s.h.collect(1);
  ASSERT_EQ(frames.size(), 1u);
  ASSERT_EQ(frames[0].skeleton_count, 2);  // no extra skeleton
  const auto& a2 = frames[0].skeletons[1];
  EXPECT_EQ(a2.source_id, 2u);
  EXPECT_LT((a2[Joint::HandR].position - Eigen::Vector3f(0.5f, 1.0f, 0.5f)).norm(), 1e-6);
  // The other joints still come from the Motive skeleton.
  EXPECT_LT((a2[Joint::Head].position - people.pose(1, 0)[Joint::Head].position).norm(), 0.001);
  EXPECT_LT((frames[0].skeletons[0][Joint::HandR].position - people.pose(0, 0)[Joint::HandR].position).norm(), 0.001);
}

TEST(NatNetTracker, FrameNumberJumpsCountAsGaps) {
  People people(UpAxis::Y, 1);
  Session s(*people.model, {});
  ASSERT_TRUE(s.start());
  for (int k : {0, 1, 4, 5, 9}) s.motive.send_frame(*people.frame(k, BoneCoordinates::Local, UpAxis::Y, 1), s.port);
  ASSERT_EQ(s.h.collect(5).size(), 5u);
  EXPECT_EQ(s.h.stats().gaps.load(), 2u + 3u);
  EXPECT_EQ(s.tracker->info()["last_frame_number"], 1009);
}

TEST(NatNetTracker, MalformedDatagramsAreCountedAndStreamingContinues) {
  People people(UpAxis::Y, 1);
  Session s(*people.model, {});
  ASSERT_TRUE(s.start());
  std::vector<std::uint8_t> buf(kMaxPacketSize);
  const auto n = encode_frame(*people.frame(0, BoneCoordinates::Local, UpAxis::Y, 1), {3, 1, 0, 0}, buf.data(),
                              buf.size());
  s.motive.send(buf.data(), n / 2, s.port);        // truncated
  const std::uint8_t tiny[] = {7, 0};
  s.motive.send(tiny, sizeof(tiny), s.port);       // shorter than a header
  const std::uint8_t odd[] = {0x34, 0x12, 0, 0};
  s.motive.send(odd, sizeof(odd), s.port);         // unknown message id
  buf[12] = 0xff, buf[13] = 0xff, buf[14] = 0xff;  // marker set count -> huge
  s.motive.send(buf.data(), n, s.port);
  s.motive.send_frame(*people.frame(1, BoneCoordinates::Local, UpAxis::Y, 1), s.port);
  const auto& frames = s.h.collect(1);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].sequence, 1001u);
  EXPECT_EQ(s.h.stats().malformed.load(), 4u);
  EXPECT_NE(s.h.stats().state.load(), core::TrackerState::Failed);
}

TEST(NatNetTracker, UnknownSkeletonTriggersANewModelRequest) {
  People people;  // two skeletons, but the server first describes only the first
  auto partial = std::make_unique<ModelDef>(*people.model);
  partial->skeleton_count = 1;
  Session s(*partial, {});
  ASSERT_TRUE(s.start());
  const int requests = s.motive.model_requests();
  s.motive.set_model(*people.model);
  s.motive.send_frame(*people.frame(0, BoneCoordinates::Local, UpAxis::Y), s.port);
  ASSERT_EQ(s.h.collect(1).size(), 1u);
  EXPECT_EQ(s.h.frames()[0].skeleton_count, 1);  // the unknown one is left out
  ASSERT_TRUE(await([&] { return s.tracker->info()["model"]["skeletons"].size() == 2; }));
  EXPECT_GT(s.motive.model_requests(), requests);
  EXPECT_GE(s.tracker->info()["unknown_skeleton_frames"].get<int>(), 1);
  s.motive.send_frame(*people.frame(1, BoneCoordinates::Local, UpAxis::Y), s.port);
  ASSERT_EQ(s.h.collect(2).size(), 2u);
  EXPECT_EQ(s.h.frames()[1].skeleton_count, 2);
}

// Issue 11, the hub's path: the tracker's context has an event loop, so both sockets and
// the connect / model timers are served on the loop's thread (which drains the ring after
// every dispatch, as the hub does) while the tracker thread parks; a stop ends it at once.
TEST(NatNetTracker, ServedFromAnEventLoopThreadItConnectsGetsTheModelAndStreams) {
  People people(UpAxis::Y, 1);
  FakeMotive motive({3, 1, 0, 0});
  motive.set_model(*people.model);
  auto tracker = make_tracker({{"command_port", motive.port()}});
  auto* raw = static_cast<NatNetTracker*>(tracker.get());
  const auto port = data_port(*tracker);

  std::vector<std::uint32_t> sequences;  // loop thread until it is joined
  std::atomic<std::size_t> received{0};
  testing::LoopServedTracker served(*tracker, [&](const core::Frame& f) {
    sequences.push_back(f.sequence);
    ++received;
  });
  core::EventLoop& loop = served.loop();

  ASSERT_TRUE(await([&] { return raw->info()["model_received"].get<bool>(); }));
  EXPECT_EQ(loop.sources(), 1u);  // one source: the data and the command socket
  EXPECT_GE(motive.connects(), 1);
  for (int k = 0; k < 5; ++k) motive.send_frame(*people.frame(k, BoneCoordinates::Local, UpAxis::Y, 1), port);
  ASSERT_TRUE(await([&] { return received.load() == 5; }));

  EXPECT_LT(served.stop_tracker(), 500ms);
  EXPECT_EQ(loop.sources(), 0u);
  served.stop();
  EXPECT_EQ(sequences, (std::vector<std::uint32_t>{1000, 1001, 1002, 1003, 1004}));
  EXPECT_EQ(served.stats().frames.load(), 5u);
  EXPECT_EQ(served.stats().malformed.load(), 0u);
  EXPECT_TRUE(served.stats().last_error.get().empty()) << served.stats().last_error.get();
}

// The command channel's timers, now run from the receive loop's wait(): connect retried
// every second until the server answers, then the model requested and (unicast) a
// keep-alive sent every second, and a new connect once the server has been silent for 2 s.
// The server here answers only the second connect, and nothing after it.
TEST(NatNetTracker, CommandTimersRetryConnectRequestTheModelKeepAliveAndReconnectAfterSilence) {
  net::BindOptions b;
  b.address = "127.0.0.1";
  net::UdpSocket server = net::UdpSocket::bind_receiver(b);
  ServerState state;
  state.info.natnet_version = state.version = {3, 1, 0, 0};
  state.info.app_version = {3, 1, 0, 0};
  testing::TrackerHarness h(make_tracker({{"command_port", server.local_endpoint().port}}));
  h.start();

  using Clock = std::chrono::steady_clock;
  std::vector<Clock::time_point> connects, model_requests, keep_alives;
  Clock::time_point answered{};
  std::vector<std::uint8_t> in(kMaxPacketSize), out(kMaxPacketSize);
  const auto deadline = Clock::now() + 10s;
  while (connects.size() < 3 && Clock::now() < deadline) {
    const auto r = server.recv(in.data(), in.size(), 20ms);
    if (r.status != net::RecvStatus::Ok) continue;
    const auto at = Clock::now();
    Header hd;
    ASSERT_TRUE(read_header(in.data(), r.size, hd));
    switch (static_cast<MessageId>(hd.id)) {
      case MessageId::Connect:
        connects.push_back(at);
        if (connects.size() == 2) {
          const auto n = respond(in.data(), r.size, state, 0, out.data(), out.size());
          ASSERT_GT(n, 0u);
          ASSERT_EQ(server.send_to(out.data(), n, r.from).status, net::SendStatus::Ok);
          answered = at;
        }
        break;
      case MessageId::RequestModelDef: model_requests.push_back(at); break;
      case MessageId::KeepAlive: keep_alives.push_back(at); break;
      default: break;
    }
  }
  ASSERT_EQ(connects.size(), 3u);
  EXPECT_GE(connects[1] - connects[0], 900ms);  // retried once a second, not spun
  EXPECT_GE(connects[2] - answered, 1900ms);    // reconnects after 2 s of silence
  EXPECT_LT(connects[2] - answered, 4s);
  ASSERT_GE(model_requests.size(), 2u);          // never answered: asked again
  EXPECT_GE(model_requests.front(), answered);   // only once the version is known
  EXPECT_LT(model_requests.front() - answered, 500ms);
  EXPECT_GE(model_requests[1] - model_requests[0], 900ms);
  ASSERT_GE(keep_alives.size(), 2u);
  EXPECT_GE(keep_alives.front(), answered);      // only once connected
  EXPECT_GE(keep_alives[1] - keep_alives[0], 900ms);
  EXPECT_TRUE(h.tracker().info()["connected"].get<bool>());
  EXPECT_TRUE(h.stats().last_error.get().empty()) << h.stats().last_error.get();
}

// ---- Input that must not kill or poison the tracker (issue 10, finding 4) -----------------

// Motive on a Western-European Windows names things in its code page: "T\xEAte" is "Tête"
// in Latin-1. nlohmann::json::dump threw on it and the tracker failed for good with 0 frames.
TEST(NatNetTracker, Latin1NamesNeitherKillTheTrackerNorItsStatus) {
  const auto dims = core::BodyDimensions::from_height(1.75f);
  const auto ref = core::forward_kinematics(dims, core::poses::tpose(dims));
  auto model = std::make_unique<ModelDef>();
  model->skeleton_count = 1;
  make_motive_skeleton("T\xEAte", 1, true, ref, UpAxis::Y, model->skeletons[0]);  // bones "T\xEAte_Hip", ...
  model->rigid_body_count = 1;
  set_name(model->rigid_bodies[0].name, "Cr\xE2ne");
  model->rigid_bodies[0].id = 40;
  model->marker_set_count = 1;
  set_name(model->marker_sets[0].name, "\xC9paule");
  // The config key is UTF-8 (TOML); it must find the Latin-1 rigid body.
  Session s(*model, {{"rigid_bodies", {{"Cr\xC3\xA2ne", "HEAD"}}}}, {.app = "Motive \xE9tudiant"});
  ASSERT_TRUE(s.start());
  const auto pose = core::forward_kinematics(dims, core::poses::walk(dims, 0.2f));
  auto f = std::make_unique<FrameOfData>();
  f->frame_number = 77;
  f->skeleton_count = 1;
  from_hub(pose, model->skeletons[0], BoneCoordinates::Local, UpAxis::Y, f->skeletons[0]);
  f->rigid_body_count = 1;
  f->rigid_bodies[0] = {.id = 40, .position = {0.1f, 1.8f, 0.2f}, .params = 1};
  s.motive.send_frame(*f, s.port);
  const auto& frames = s.h.collect(1);
  ASSERT_EQ(frames.size(), 1u);
  ASSERT_EQ(frames[0].skeleton_count, 2);  // the Motive skeleton and the rigid bodies' own
  EXPECT_EQ(frames[0].skeletons[0].source_id, 1u);
  expect_matches(frames[0].skeletons[0], pose);  // every bone mapped through the converted names
  EXPECT_EQ(frames[0].skeletons[1].source_id, kRigidBodySkeletonId);
  EXPECT_EQ(frames[0].skeletons[1][Joint::Head].confidence, core::Confidence::High);
  EXPECT_EQ(s.h.stats().state.load(), core::TrackerState::Running);
  EXPECT_EQ(s.h.stats().malformed.load(), 0u);
  const auto info = s.tracker->info();
  EXPECT_NO_THROW((void)info.dump());
  EXPECT_EQ(info["server_info"]["app"], "Motive \xC3\xA9tudiant");
  ASSERT_EQ(info["model"]["skeletons"].size(), 1u);
  EXPECT_EQ(info["model"]["skeletons"][0]["name"], "T\xC3\xAAte");
  EXPECT_EQ(info["model"]["skeletons"][0]["mapped_joints"], 21);
  EXPECT_EQ(info["model"]["rigid_bodies"][0]["name"], "Cr\xC3\xA2ne");
  EXPECT_EQ(info["model"]["marker_sets"][0], "\xC3\x89paule");
}

// A server info from anyone but the server, on the data port or the command port, switched
// the decoder's version, and valid frames then counted as malformed for 2 s.
TEST(NatNetTracker, ServerInfoFromAStrangerDoesNotSwitchTheVersion) {
  People people(UpAxis::Y, 1);
  Session s(*people.model, {});
  const auto command_port = s.tracker->command_endpoint().port;
  ASSERT_TRUE(s.start());
  ServerInfo stranger;
  std::memcpy(stranger.app_name.data(), "Impostor", 9);
  stranger.natnet_version = {2, 5, 0, 0};
  std::uint8_t buf[512];
  const auto n = encode_server_info(stranger, buf, sizeof(buf));
  testing::LoopbackSender to_data(s.port), to_command(command_port);
  to_data.send(buf, n);
  to_command.send(buf, n);
  ASSERT_TRUE(await([&] { return s.tracker->info()["foreign_replies"].get<int>() == 2; }));
  for (int k = 0; k < 3; ++k) s.motive.send_frame(*people.frame(k, BoneCoordinates::Local, UpAxis::Y, 1), s.port);
  ASSERT_EQ(s.h.collect(3).size(), 3u);
  EXPECT_EQ(s.h.stats().malformed.load(), 0u);
  EXPECT_EQ(s.tracker->info()["data_version"], "3.1.0.0");
  EXPECT_EQ(s.tracker->info()["server_info"]["app"], "Motive");
}

// One corrupt frame number added up to 2^20 to gaps.
TEST(NatNetTracker, CorruptFrameNumberIsARestartNotAMillionGaps) {
  People people(UpAxis::Y, 1);
  Session s(*people.model, {});
  ASSERT_TRUE(s.start());
  for (int k : {0, 1, 2}) {
    auto f = people.frame(k, BoneCoordinates::Local, UpAxis::Y, 1);
    if (k == 1) f->frame_number += (1 << 20) - 2;  // corrupt: still within the old 2^20 limit
    s.motive.send_frame(*f, s.port);
  }
  s.motive.send_frame(*people.frame(4, BoneCoordinates::Local, UpAxis::Y, 1), s.port);  // 1003 lost
  ASSERT_EQ(s.h.collect(4).size(), 4u);
  EXPECT_EQ(s.h.stats().gaps.load(), 1u);  // only the frame really missing
  EXPECT_EQ(s.tracker->info()["sequence_restarts"], 2);  // to the corrupt number and back
}

// A frame whose rigid body (standing in for HEAD) has the rotation (4, 5, 6, 7), or whose
// skeleton bone has a NaN, is malformed and never published; streaming goes on.
TEST(NatNetTracker, FramesWithNonUnitRotationsOrNaNsAreMalformedNotPublished) {
  People people(UpAxis::Y, 1);
  Session s(*people.model, {{"rigid_bodies", {{"HeadRig", "HEAD"}}}});
  ASSERT_TRUE(s.start());
  auto bad_rotation = people.frame(0, BoneCoordinates::Local, UpAxis::Y, 1);
  bad_rotation->rigid_body_count = 1;
  bad_rotation->rigid_bodies[0] = {.id = 40, .position = {0, 1.7f, 0}, .rotation = {4, 5, 6, 7}, .params = 1};
  s.motive.send_frame(*bad_rotation, s.port);
  auto bad_position = people.frame(1, BoneCoordinates::Local, UpAxis::Y, 1);
  bad_position->skeletons[0].bones[3].position.x = std::nanf("");
  s.motive.send_frame(*bad_position, s.port);
  s.motive.send_frame(*people.frame(2, BoneCoordinates::Local, UpAxis::Y, 1), s.port);
  const auto& frames = s.h.collect(1);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].sequence, 1002u);
  EXPECT_EQ(s.h.stats().malformed.load(), 2u);  // both arrived before the good frame, on the same socket
  EXPECT_EQ(s.h.stats().state.load(), core::TrackerState::Running);
}

std::vector<std::uint8_t> load(const std::string& name) {
  std::ifstream in(std::string(MH_TEST_DATA_DIR) + "/natnet/" + name, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(NatNetTracker, ForcedVersionDecodesACaptureWithoutAServer) {
  // No server answers (the command port is one nobody listens on): version "3.0" still
  // decodes the Motive 2.1 capture; rigid body 2 (by id) becomes HEAD.
  auto tracker = make_tracker({{"command_port", 9}, {"version", "3.0"}, {"rigid_bodies", {{"2", "HEAD"}}}});
  const auto port = data_port(*tracker);
  testing::TrackerHarness h(std::move(tracker));
  h.start();
  FakeMotive sender({3, 0, 0, 0});
  const auto p = load("mocapframe_packet_v3.bin");
  sender.send(p.data(), p.size(), port);
  const auto& frames = h.collect(1);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].sequence, 162734u);
  ASSERT_EQ(frames[0].skeleton_count, 1);
  EXPECT_EQ(frames[0].skeletons[0][Joint::Head].confidence, core::Confidence::High);
  EXPECT_GT(frames[0].source_time_ns, 0);
}

TEST(NatNetTracker, AutoVersionDropsFramesUntilTheServerAnswers) {
  auto tracker = make_tracker({{"command_port", 9}});
  auto* raw = tracker.get();
  const auto port = data_port(*tracker);
  testing::TrackerHarness h(std::move(tracker));
  h.start();
  FakeMotive sender({3, 0, 0, 0});
  const auto p = load("mocapframe_packet_v3.bin");
  for (int i = 0; i < 3; ++i) sender.send(p.data(), p.size(), port);
  ASSERT_TRUE(await([&] { return raw->info()["frames_before_version"].get<int>() == 3; }));
  EXPECT_TRUE(h.collect(1, 50ms).empty());
  EXPECT_EQ(raw->info()["data_version"], "unknown");
  EXPECT_EQ(h.stats().malformed.load(), 0u);
}

TEST(NatNetTracker, ConfigErrorsNameTheKey) {
  core::Registry r;
  mh_register_tracker_natnet(r);
  const auto* type = r.trackers.find("natnet");
  auto try_create = [&](nlohmann::json v) -> std::string {
    v.emplace("data_port", 0);
    v.emplace("connection", "unicast");
    v.emplace("local_address", "127.0.0.1");
    if (auto e = core::validate_params(type->params, v)) return e->key;
    try {
      type->create(core::Params(v), {});
    } catch (const core::ConfigError& e) {
      return e.key();
    }
    return "";
  };
  EXPECT_EQ(try_create({{"version", "7.0"}}), "version");
  EXPECT_EQ(try_create({{"version", "three"}}), "version");
  EXPECT_EQ(try_create({{"rigid_bodies", {{"HeadRig", "NOSE"}}}}), "rigid_bodies");
  EXPECT_EQ(try_create({{"server_address", "no.such.host.invalid"}}), "server_address");
  EXPECT_EQ(try_create({{"up_axis", "x"}}), "up_axis");
  EXPECT_EQ(try_create({{"version", "2.9"}}), "");
}

TEST(NatNetTracker, ParsesVersions) {
  Version v;
  EXPECT_TRUE(parse_version("3.1", v));
  EXPECT_EQ(v, (Version{3, 1, 0, 0}));
  EXPECT_TRUE(parse_version("2.9.0.0", v));
  EXPECT_FALSE(parse_version("1.4", v));
  EXPECT_FALSE(parse_version("3", v));
  EXPECT_FALSE(parse_version("3.", v));
  EXPECT_FALSE(parse_version("3.1.0.0.0", v));
  EXPECT_FALSE(parse_version("3.256", v));
}

}  // namespace
}  // namespace mh::trackers::natnet
