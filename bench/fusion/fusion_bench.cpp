// Fusion benchmarks (Google Benchmark): calibration solve time on 10 s of a precise 120 Hz
// reference and a Kinect-like 30 Hz target, fusion cost per fused frame, One Euro cost per
// joint, simulate cost per frame.
#include <benchmark/benchmark.h>

#include "fusion/calibration.hpp"
#include "fusion/fusion.hpp"
#include "fusion/one_euro.hpp"
#include "fusion/fusion_test_util.hpp"  // tests/fusion: ground-truth streams

namespace {

using namespace mh;
using fusion::testing::make_stream;
using fusion::testing::merge;
using fusion::testing::scene_truth;
using fusion::testing::StreamSpec;
using trackers::synthetic::Motion;
using trackers::synthetic::Scene;
using trackers::synthetic::SceneConfig;

void BM_CalibrationSolve(benchmark::State& state) {
  const int people = static_cast<int>(state.range(0));
  Scene scene(SceneConfig{.people = people, .seed = 7, .motion = Motion::Walk});
  StreamSpec a;
  a.rate = 120;
  StreamSpec b;
  b.tracker = 2;
  b.rate = 30;
  b.latency = 0.06;
  b.sim.noise_position = 0.02;
  b.sim.frame.position = {1.5, 0.8, -2.5};
  b.sim.frame.rotation_deg = {4, 140, -2};
  b.source_id_base = 100;
  const auto sa = fusion::testing::samples(make_stream(scene_truth(scene), people, 10.0, a));
  const auto sb = fusion::testing::samples(make_stream(scene_truth(scene), people, 10.0, b));
  double err = 0;
  for (auto _ : state) {
    auto r = fusion::solve_calibration(sa, sb);
    err = fusion::testing::rotation_error_deg(r.rotation, core::quat_from_euler_xyz_deg(b.sim.frame.rotation_deg));
    benchmark::DoNotOptimize(r);
  }
  state.counters["rotation_error_deg"] = err;
}
BENCHMARK(BM_CalibrationSolve)->Arg(1)->Arg(2)->Arg(4)->Unit(benchmark::kMillisecond);

void BM_FusionPerFrame(benchmark::State& state) {
  const int people = static_cast<int>(state.range(0));
  Scene scene(SceneConfig{.people = people, .seed = 7, .motion = Motion::Walk});
  StreamSpec a;
  a.rate = 120;
  a.sim.noise_position = 0.003;
  StreamSpec b;
  b.tracker = 2;
  b.rate = 30;
  b.sim.noise_position = 0.02;
  const auto frames = merge({make_stream(scene_truth(scene), people, 4.0, a), make_stream(scene_truth(scene), people, 4.0, b)});
  fusion::FusionConfig c;
  c.members = {fusion::MemberConfig{.id = 1, .type = "natnet"}, fusion::MemberConfig{.id = 2, .type = "azure-kinect"}};
  for (auto& m : c.members) m.accuracy = fusion::default_accuracy(m.type, fusion::testing::builtin_accuracy());
  fusion::FusionEngine e(c);
  core::Frame out;
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& f = frames[i++ % frames.size()];
    e.add_frame(f);
    benchmark::DoNotOptimize(e.fuse(e.latest_time_ns(), out));
  }
  state.SetItemsProcessed(state.iterations() * people);  // fused skeletons
}
BENCHMARK(BM_FusionPerFrame)->Arg(1)->Arg(4);

void BM_OneEuroPerJoint(benchmark::State& state) {
  fusion::SkeletonFilter f;
  Scene scene(SceneConfig{.people = 1, .seed = 7, .motion = Motion::Walk});
  core::Skeleton s;
  scene.sample(1.0, 0, s);
  std::int64_t t = 0;
  for (auto _ : state) {
    t += 8'333'333;
    core::Skeleton k = s;
    f.apply(k, t);
    benchmark::DoNotOptimize(k);
  }
  state.SetItemsProcessed(state.iterations() * core::kJointCount);  // items = joints
}
BENCHMARK(BM_OneEuroPerJoint);

void BM_SimulatePerFrame(benchmark::State& state) {
  fusion::SimulateConfig c;
  c.noise_position = 0.02;
  c.noise_rotation_deg = 2;
  c.bias = 0.02;
  c.frame.rotation_deg = {0, 90, 0};
  fusion::Degrader d(c);
  Scene scene(SceneConfig{.people = 2, .seed = 7, .motion = Motion::Walk});
  StreamSpec s;
  const auto frames = make_stream(scene_truth(scene), 2, 1.0, s);
  std::size_t i = 0;
  for (auto _ : state) {
    core::Frame f = frames[i++ % frames.size()];
    d.apply(f, 0.0);
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_SimulatePerFrame);

}  // namespace

BENCHMARK_MAIN();
