// Decode cost per packet: MMH OSC, NatNet (a real Motive 2.1 capture), Xsens MVN type 02
// and a VMC bundle (both built by the project's encoders from a walking synthetic person).
#include <benchmark/benchmark.h>

#include <fstream>
#include <iterator>
#include <vector>

#include "net/mmh_protocol.hpp"
#include "trackers/natnet/natnet_protocol.hpp"
#include "../bench_skeleton.hpp"
#include "trackers/synthetic/synthetic_scene.hpp"
#include "trackers/vmc/vmc_encoder.hpp"
#include "trackers/vmc/vmc_protocol.hpp"
#include "trackers/xsens/xsens_encoder.hpp"
#include "trackers/xsens/xsens_protocol.hpp"

namespace {

using namespace mh;

using bench::walking_person;

std::vector<std::uint8_t> read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void BM_DecodeMmh(benchmark::State& state) {
  const auto s = walking_person();
  alignas(8) char buf[net::mmh::kDatagramSize];
  const auto n = net::mmh::encode(s, 1001, core::Posture::Stand, 7, net::mmh::QuaternionLayout::Seed, buf, sizeof buf);
  net::mmh::Decoded out;
  for (auto _ : state) benchmark::DoNotOptimize(net::mmh::decode_into(buf, n, net::mmh::QuaternionLayout::Seed, out));
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * n));
}
BENCHMARK(BM_DecodeMmh);

void BM_DecodeNatNetCapture(benchmark::State& state) {
  const auto pkt = read_file(std::string(MH_TEST_DATA_DIR) + "/natnet/mocapframe_packet_v3.bin");
  if (pkt.empty()) {
    state.SkipWithError("capture not found");
    return;
  }
  static trackers::natnet::FrameOfData frame;
  for (auto _ : state) benchmark::DoNotOptimize(trackers::natnet::decode_frame(pkt.data(), pkt.size(), {3, 0}, frame));
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * pkt.size()));
}
BENCHMARK(BM_DecodeNatNetCapture);

void BM_DecodeXsensPose(benchmark::State& state) {
  namespace xs = trackers::xsens;
  std::vector<xs::Datagram> datagrams;
  xs::encode_pose_quaternion(xs::body_pose_from_skeleton(walking_person()), xs::HeaderFields{}, xs::kDefaultMaxDatagram,
                             datagrams);
  const auto& d = datagrams.at(0);
  xs::Header h;
  xs::BodyPose pose;
  for (auto _ : state) {
    benchmark::DoNotOptimize(xs::parse_header(d.data(), d.size(), h));
    benchmark::DoNotOptimize(xs::decode_pose_quaternion(
        std::span<const std::uint8_t>(d.data() + xs::kHeaderSize, d.size() - xs::kHeaderSize), h.items, pose));
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * d.size()));
}
BENCHMARK(BM_DecodeXsensPose);

void BM_DecodeVmcBundle(benchmark::State& state) {
  namespace vmc = trackers::vmc;
  const auto avatar = vmc::avatar_from_skeleton(walking_person());
  std::vector<char> buf(8192);
  const auto n = vmc::encode_bundle(avatar, 1.0f, vmc::EncodeOptions{}, buf.data(), buf.size());
  vmc::AvatarState state_out;
  for (auto _ : state) benchmark::DoNotOptimize(vmc::decode_packet(buf.data(), n, state_out));
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * n));
}
BENCHMARK(BM_DecodeVmcBundle);

}  // namespace

BENCHMARK_MAIN();
