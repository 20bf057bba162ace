// The mmh-osc tracker on an ephemeral loopback port: frame grouping, malformed input, gaps,
// stop latency, and a hub-to-hub chain through the mmh-osc output.
#include "trackers/mmh_osc/mmh_osc_tracker.hpp"

#include <gtest/gtest.h>

#include <spdlog/sinks/null_sink.h>

#include <cstring>
#include <random>

#include "core/event_loop.hpp"
#include "core/registry.hpp"
#include "core/spsc_ring.hpp"
#include "net/mmh_test_util.hpp"
#include "outputs/mmh_osc/mmh_osc_output.hpp"
#include "support/loop_served_tracker.hpp"
#include "support/tracker_harness.hpp"
#include "support/udp_loopback.hpp"

void mh_register_tracker_mmh_osc(mh::core::Registry& r);

namespace mh::trackers::mmh_osc {
namespace {

using namespace std::chrono_literals;
namespace mmh = net::mmh;

std::unique_ptr<core::Tracker> make_tracker(nlohmann::json values) {
  core::Registry r;
  mh_register_tracker_mmh_osc(r);
  const core::TrackerType* type = r.trackers.find("mmh-osc");
  EXPECT_NE(type, nullptr);
  if (!values.contains("host")) values["host"] = "127.0.0.1";
  if (!values.contains("port")) values["port"] = 0;  // ephemeral: tests run in parallel
  const auto err = core::validate_params(type->params, values);
  EXPECT_FALSE(err) << (err ? err->key + ": " + err->message : "");
  return type->create(core::Params(values), core::FactoryEnv{});
}

std::uint16_t port_of(const core::Tracker& t) { return t.info()["port"].get<std::uint16_t>(); }

// Sends MMH datagrams (and garbage) to the tracker under test.
class Sender : public testing::LoopbackSender {
 public:
  explicit Sender(std::uint16_t port, mmh::QuaternionLayout layout = mmh::QuaternionLayout::MotionHubUnityPlugin)
      : LoopbackSender(port), layout_(layout) {}

  core::Skeleton send(std::int32_t wire_id, std::int32_t frame_index) {
    const core::Skeleton s = testing::random_skeleton(rng_);
    char buf[mmh::kDatagramSize];
    const auto n = mmh::encode(s, wire_id, s.posture, frame_index, layout_, buf, sizeof(buf));
    LoopbackSender::send(buf, n);
    return s;
  }
  void send_raw(const void* data, std::size_t size) { LoopbackSender::send(data, size); }

 private:
  std::mt19937 rng_{4242};
  mmh::QuaternionLayout layout_;
};

TEST(MmhOscTracker, GroupsBackToBackDatagramsOfOneSenderFrame) {
  auto tracker = make_tracker({});
  Sender tx(port_of(*tracker));
  // Queued before the tracker runs, so they are drained back to back deterministically.
  const auto a0 = tx.send(1001, 10), a1 = tx.send(1002, 10), a2 = tx.send(1003, 10);
  const auto b0 = tx.send(1001, 11), b1 = tx.send(1002, 11);
  const auto c0 = tx.send(1001, 14);  // sender frames 12 and 13 never arrive
  testing::TrackerHarness h(std::move(tracker), 5);
  h.start();
  const auto& frames = h.collect(3);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].sequence, 10u);
  EXPECT_EQ(frames[1].sequence, 11u);
  EXPECT_EQ(frames[2].sequence, 14u);
  ASSERT_EQ(frames[0].skeleton_count, 3);
  ASSERT_EQ(frames[1].skeleton_count, 2);
  ASSERT_EQ(frames[2].skeleton_count, 1);
  EXPECT_EQ(frames[0].tracker_id, 5);
  EXPECT_EQ(frames[0].skeletons[2].source_id, 1003u);
  testing::expect_same_pose(a0, frames[0].skeletons[0]);
  testing::expect_same_pose(a1, frames[0].skeletons[1]);
  testing::expect_same_pose(a2, frames[0].skeletons[2]);
  testing::expect_same_pose(b0, frames[1].skeletons[0]);
  testing::expect_same_pose(b1, frames[1].skeletons[1]);
  testing::expect_same_pose(c0, frames[2].skeletons[0]);
  EXPECT_EQ(h.stats().gaps.load(), 2u);
  EXPECT_EQ(h.stats().malformed.load(), 0u);
  EXPECT_GT(frames[0].receive_time_ns, 0);
}

// Issue 11: 100 idle trackers cost 1,000 poll wake-ups a second. Served from an event loop
// (the hub's path), an idle mmh-osc tracker has no timer: the loop sleeps until a datagram.
TEST(MmhOscTracker, IdleTrackerOnAnEventLoopCausesNoWakeUps) {
  auto tracker = make_tracker({});
  Sender tx(port_of(*tracker));
  std::atomic<std::size_t> received{0};
  testing::LoopServedTracker served(*tracker, [&](const core::Frame&) { ++received; }, 16);
  // Datagrams until one comes through (the source is attached and served from the loop),
  // then every one sent is in: nothing is left to wake the loop.
  std::size_t sent = 0;
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (received.load() == 0 && std::chrono::steady_clock::now() < deadline) {
    tx.send(1001, static_cast<std::int32_t>(sent++));
    std::this_thread::sleep_for(5ms);
  }
  while (received.load() < sent && std::chrono::steady_clock::now() < deadline) std::this_thread::yield();
  ASSERT_EQ(received.load(), sent);
  const std::uint64_t before = served.loop().wakeups();
  std::this_thread::sleep_for(300ms);  // the old receive loop woke every 100 ms here
  EXPECT_EQ(served.loop().wakeups(), before);

  EXPECT_LT(served.stop_tracker(), 200ms);
  served.stop();
  EXPECT_EQ(served.stats().malformed.load(), 0u);
}

TEST(MmhOscTracker, SendingTrackersAreSeparateFramesAndGapsAreCountedPerSender) {
  auto tracker = make_tracker({});
  Sender tx(port_of(*tracker));
  tx.send(1000, 100), tx.send(2000, 7), tx.send(1000, 101), tx.send(2000, 8);
  testing::TrackerHarness h(std::move(tracker));
  h.start();
  const auto& frames = h.collect(4);
  ASSERT_EQ(frames.size(), 4u);
  EXPECT_EQ(frames[1].skeletons[0].source_id, 2000u);
  EXPECT_EQ(h.stats().gaps.load(), 0u);  // interleaved senders are not gaps
}

TEST(MmhOscTracker, RepeatedBodyStartsANewFrameEvenWithTheSameIndex) {
  auto tracker = make_tracker({});
  Sender tx(port_of(*tracker));
  tx.send(1001, 0), tx.send(1001, 0);
  testing::TrackerHarness h(std::move(tracker));
  h.start();
  EXPECT_EQ(h.collect(2).size(), 2u);
}

TEST(MmhOscTracker, CountsMalformedDatagramsAndKeepsReceiving) {
  auto tracker = make_tracker({});
  Sender tx(port_of(*tracker));
  testing::TrackerHarness h(std::move(tracker));
  h.start();

  std::mt19937 rng(77);
  std::vector<char> garbage(300);
  for (auto& c : garbage) c = static_cast<char>(rng());
  std::vector<char> oversized(5000, 0);
  char valid[mmh::kDatagramSize];
  const core::Skeleton s = testing::random_skeleton(rng);
  mmh::encode(s, 1001, s.posture, 1, mmh::QuaternionLayout::Seed, valid, sizeof(valid));
  char wrong_address[mmh::kDatagramSize];
  std::memcpy(wrong_address, valid, sizeof(valid));
  wrong_address[21] = 'x';

  int bad = 0;
  tx.send(1001, 1);
  tx.send_raw(garbage.data(), garbage.size()), ++bad;
  tx.send(1001, 2);
  tx.send_raw(valid, 500), ++bad;  // truncated
  tx.send_raw(wrong_address, sizeof(wrong_address)), ++bad;
  tx.send_raw(oversized.data(), oversized.size()), ++bad;
  tx.send_raw(valid, 0), ++bad;  // empty datagram
  tx.send(1001, 3);
  const auto& frames = h.collect(3);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[2].sequence, 3u);
  EXPECT_EQ(h.stats().malformed.load(), static_cast<std::uint64_t>(bad));
  EXPECT_EQ(h.stats().gaps.load(), 0u);
  EXPECT_EQ(h.tracker().info()["datagrams"], 3 + bad);
  EXPECT_EQ(h.stats().state.load(), core::TrackerState::Running);
}

// Issue 10: values the decoder must refuse, and a corrupt frame index.
std::vector<char> encoded(const core::Skeleton& s, mmh::QuaternionLayout layout = mmh::QuaternionLayout::Xyzw) {
  std::vector<char> buf(mmh::kDatagramSize);
  EXPECT_EQ(mmh::encode(s, 1001, s.posture, 3, layout, buf.data(), buf.size()), mmh::kDatagramSize);
  return buf;
}

TEST(MmhOscDecode, NonUnitRotationsAndFarPositionsAreRejectedNamingTheJoint) {
  std::mt19937 rng(31);
  for (const auto layout : {mmh::QuaternionLayout::Xyzw, mmh::QuaternionLayout::MotionHubUnityPlugin}) {
    core::Skeleton s = testing::random_skeleton(rng);
    s.joints[core::index(core::Joint::Hips)].rotation = Eigen::Quaternionf(7, 4, 5, 6);
    s.joints[core::index(core::Joint::Hips)].confidence = core::Confidence::High;  // NONE joints carry nothing
    auto b = encoded(s, layout);
    auto r = mmh::decode(b.data(), b.size(), layout).result;
    EXPECT_EQ(r.error, mmh::DecodeError::NotUnitQuaternion);
    EXPECT_EQ(r.joint, static_cast<int>(core::index(core::Joint::Hips)));
    s = testing::random_skeleton(rng);
    s.joints[core::index(core::Joint::HandL)].rotation = Eigen::Quaternionf(0, 0, 0, 0);
    s.joints[core::index(core::Joint::HandL)].confidence = core::Confidence::Low;
    b = encoded(s, layout);
    EXPECT_EQ(mmh::decode(b.data(), b.size(), layout).result.error, mmh::DecodeError::NotUnitQuaternion);
    s = testing::random_skeleton(rng);
    s.joints[core::index(core::Joint::Head)].position.y() = 1e5f;
    s.joints[core::index(core::Joint::Head)].confidence = core::Confidence::Medium;
    b = encoded(s, layout);
    r = mmh::decode(b.data(), b.size(), layout).result;
    EXPECT_EQ(r.error, mmh::DecodeError::OutOfRange);
    EXPECT_EQ(r.joint, static_cast<int>(core::index(core::Joint::Head)));
  }
}

TEST(MmhOscDecode, NearUnitRotationsAreNormalisedAndUnitOnesKeptBitExact) {
  std::mt19937 rng(32);
  core::Skeleton s = testing::random_skeleton(rng);
  s.joints[0].rotation = Eigen::Quaternionf(0.996f, 0, 0, 0);
  const auto b = encoded(s);
  const auto d = mmh::decode(b.data(), b.size(), mmh::QuaternionLayout::Xyzw);
  ASSERT_TRUE(d.ok()) << mmh::describe(d.result.error);
  EXPECT_FLOAT_EQ(d.value.skeleton.joints[0].rotation.w(), 1.0f);
  for (std::size_t j = 1; j < core::kJointCount; ++j)
    EXPECT_EQ(d.value.skeleton.joints[j].rotation.coeffs(), s.joints[j].rotation.coeffs()) << core::kJoints[j].name;
}

// oscpack 1.1.0 reads past the end after a blob larger than the message (found by
// fuzz_vmc); the shared guard (net/osc_guard.hpp) rejects it for MMH too.
TEST(MmhOscDecode, OversizedBlobIsRejectedBeforeOscpackReadsIt) {
  std::vector<char> m = {'/', 'm', 'h', '/', 's', 'k', 'e', 'l', 'e', 't', 'o', 'n', '/', 0, 0, 0,
                         ',', 'b', 'b', 'i', 0, 0, 0, 0, 0x73, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  const auto bare = mmh::decode(m.data(), m.size(), mmh::QuaternionLayout::Xyzw);
  EXPECT_FALSE(bare.ok());
  std::vector<char> b = {'#', 'b', 'u', 'n', 'd', 'l', 'e', 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0,
                         static_cast<char>(m.size())};
  b.insert(b.end(), m.begin(), m.end());
  EXPECT_FALSE(mmh::decode(b.data(), b.size(), mmh::QuaternionLayout::Xyzw).ok());
  EXPECT_EQ(mmh::fuzz_one_input(reinterpret_cast<const std::uint8_t*>(b.data()), b.size()), 0);
}

// Found by fuzz_mmh: the type tag string ",III...bI" ends with a NUL followed by a 'c' pad
// byte; oscpack then takes the tags to run on to the next word ending in NUL, reads the
// arguments 20 bytes later, and a zero "blob" there lands on a size of 49658: out of bounds.
TEST(MmhOscDecode, NonNulPaddingIsRejectedBeforeOscpackReadsIt) {
  std::vector<char> m(136, 0);
  const char head[] = "/\0\0\0,IIIcccccccccbbbbbbbbbbbbI";
  std::memcpy(m.data(), head, sizeof(head) - 1);  // tags end at byte 30 (NUL)
  m[31] = 'c';                                     // the pad byte
  for (int i = 32; i <= 48; ++i) m[static_cast<std::size_t>(i)] = 'c';
  m[126] = static_cast<char>(0xc1), m[127] = static_cast<char>(0xfa);
  m[128] = m[129] = m[130] = static_cast<char>(0x80), m[135] = 7;  // the rest of the fuzzer's input
  EXPECT_FALSE(mmh::decode(m.data(), m.size(), mmh::QuaternionLayout::Xyzw).ok());
  EXPECT_EQ(mmh::fuzz_one_input(reinterpret_cast<const std::uint8_t*>(m.data()), m.size()), 0);
  m[31] = 0;  // NUL padding: a well-formed (if useless) message, which the guard passes
  EXPECT_EQ(mmh::decode(m.data(), m.size(), mmh::QuaternionLayout::Xyzw).result.error,
            mmh::DecodeError::WrongAddress);
}

TEST(MmhOscTracker, NonUnitRotationIsMalformedAndNeverPublished) {
  auto tracker = make_tracker({{"quaternion_layout", "xyzw"}});
  Sender tx(port_of(*tracker), mmh::QuaternionLayout::Xyzw);
  std::mt19937 rng(33);
  core::Skeleton bad = testing::random_skeleton(rng);
  bad.joints[0].rotation = Eigen::Quaternionf(7, 4, 5, 6);
  const auto b = encoded(bad);
  tx.send_raw(b.data(), b.size());
  tx.send(1001, 4);
  testing::TrackerHarness h(std::move(tracker));
  h.start();
  const auto& frames = h.collect(1);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].sequence, 4u);
  EXPECT_EQ(h.stats().malformed.load(), 1u);
}

// One corrupt frame index added up to 2^20 gaps.
TEST(MmhOscTracker, CorruptFrameIndexIsARestartNotAMillionGaps) {
  auto tracker = make_tracker({});
  Sender tx(port_of(*tracker));
  for (std::int32_t k : {10, 11, 11 + (1 << 20) - 1, 12, 14}) tx.send(1001, k);
  testing::TrackerHarness h(std::move(tracker));
  h.start();
  ASSERT_EQ(h.collect(5).size(), 5u);
  EXPECT_EQ(h.stats().gaps.load(), 1u);  // frame 13
  EXPECT_EQ(h.tracker().info()["sequence_restarts"], 2);
}

TEST(MmhOscTracker, InfoNamesBoundAddressAndLastSender) {
  auto tracker = make_tracker({});
  const auto port = port_of(*tracker);
  EXPECT_EQ(tracker->info()["bound"], "127.0.0.1:" + std::to_string(port));
  EXPECT_TRUE(tracker->info()["last_sender"].is_null());
  Sender tx(port);
  tx.send(1000, 1);
  testing::TrackerHarness h(std::move(tracker));
  h.start();
  ASSERT_EQ(h.collect(1).size(), 1u);
  EXPECT_EQ(h.tracker().info()["last_sender"], "127.0.0.1:" + std::to_string(tx.port()));
}

TEST(MmhOscTracker, ReceiveTimeIsWhenTheDatagramArrived) {
  auto tracker = make_tracker({});
  Sender tx(port_of(*tracker));
  testing::TrackerHarness h(std::move(tracker));
  h.start();
  const std::int64_t before = core::now_ns();
  tx.send(1000, 1);
  const auto& frames = h.collect(1);
  const std::int64_t after = core::now_ns();
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_GE(frames[0].receive_time_ns, before);
  EXPECT_LE(frames[0].receive_time_ns, after);
}

TEST(MmhOscTracker, StopsWellWithinASecondWhenIdle) {
  testing::TrackerHarness h(make_tracker({}));
  h.start();
  h.collect(1, 50ms);  // let it block in recv
  const auto t0 = std::chrono::steady_clock::now();
  h.stop();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 500ms);
  EXPECT_EQ(h.stats().state.load(), core::TrackerState::Stopped);
}

TEST(MmhOscTracker, LegacyLayoutIsDecodedBackToHubSpace) {
  auto tracker = make_tracker({{"quaternion_layout", "legacy-unity-plugin"}});
  Sender tx(port_of(*tracker), mmh::QuaternionLayout::LegacyUnityPlugin);
  const auto s = tx.send(3001, 9);
  testing::TrackerHarness h(std::move(tracker));
  h.start();
  const auto& frames = h.collect(1);
  ASSERT_EQ(frames.size(), 1u);
  testing::expect_same_pose(s, frames[0].skeletons[0]);
}

TEST(MmhOscTracker, ChainsWithTheMmhOscOutputOfAnotherHub) {
  auto tracker = make_tracker({});
  const auto port = port_of(*tracker);
  testing::TrackerHarness h(std::move(tracker));
  h.start();

  outputs::mmh_osc::Config cfg;
  cfg.destinations.push_back(net::resolve_host("127.0.0.1", port));
  outputs::mmh_osc::MmhOscOutput out(cfg);
  out.start();
  std::mt19937 rng(3);
  core::Frame f;
  f.tracker_id = 2;
  f.sequence = 500;
  f.receive_time_ns = core::now_ns();
  *f.add_skeleton() = testing::random_skeleton(rng, 4);
  *f.add_skeleton() = testing::random_skeleton(rng, 9);
  out.on_frame(f);
  f.sequence = 501;
  out.on_frame(f);

  const auto& frames = h.collect(2);
  ASSERT_GE(frames.size(), 2u);
  // The two skeletons of one sender frame may be split if the tracker drains between
  // them; what is guaranteed is every skeleton arriving intact with its wire id.
  std::size_t total = 0;
  for (const auto& fr : h.collect(4, 200ms)) {
    for (std::size_t i = 0; i < fr.skeleton_count; ++i, ++total) {
      const auto& got = fr.skeletons[i];
      const auto& src = got.source_id == 2004u ? f.skeletons[0] : f.skeletons[1];
      EXPECT_TRUE(got.source_id == 2004u || got.source_id == 2009u) << got.source_id;
      testing::expect_same_pose(src, got);
    }
  }
  EXPECT_EQ(total, 4u);
  EXPECT_EQ(h.stats().malformed.load(), 0u);
}

TEST(MmhOscTracker, PortInUseIsAConfigErrorNamingThePort) {
  net::BindOptions o;
  o.address = "127.0.0.1";
  o.reuse_address = false;
  net::UdpSocket taken = net::UdpSocket::bind_receiver(o);
  Config cfg;
  cfg.bind.address = "127.0.0.1";
  cfg.bind.port = taken.local_endpoint().port;
  try {
    MmhOscTracker t(cfg);
    FAIL() << "bound a port already in use";
  } catch (const core::ConfigError& e) {
    EXPECT_EQ(e.key(), "port");
    EXPECT_NE(std::string(e.what()).find(std::to_string(cfg.bind.port)), std::string::npos) << e.what();
  }
}

TEST(MmhOscTracker, MulticastGroupThatIsNotMulticastIsAConfigError) {
  Config cfg;
  cfg.bind.address = "0.0.0.0";
  cfg.bind.multicast_group = "10.0.0.1";
  try {
    MmhOscTracker t(cfg);
    FAIL() << "accepted a unicast address as group";
  } catch (const core::ConfigError& e) {
    EXPECT_EQ(e.key(), "multicast_group");
  }
}

}  // namespace
}  // namespace mh::trackers::mmh_osc
