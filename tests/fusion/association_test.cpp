// Association: optimal assignment on known matrices, and fused identities that survive
// people crossing at 0.5 m, including a member that swaps its own body ids.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "fusion/association.hpp"
#include "fusion/fusion.hpp"
#include "fusion_test_util.hpp"

namespace mh::fusion {
namespace {

using testing::crossing_truth;
using testing::kT0;
using testing::make_stream;
using testing::merge;
using testing::StreamSpec;

TEST(Assignment, FindsTheMinimumTotalCostNotTheGreedyOne) {
  // Greedy would take (0,0)=1 and then (1,1)=10: total 11. Optimal: (0,1)+(1,0) = 2+3 = 5.
  const float cost[] = {1, 2, 3, 10};
  int m[2];
  EXPECT_EQ(solve_assignment(cost, 2, 2, 2, m), 2u);
  EXPECT_EQ(m[0], 1);
  EXPECT_EQ(m[1], 0);
}

TEST(Assignment, RectangularAndForbiddenPairsStayUnassigned) {
  // 3 bodies, 2 people; body 2 is beyond the gate for everyone.
  const float F = kForbidden;
  const float cost[] = {0.1f, 0.9f, 0.8f, 0.2f, F, F};
  int m[3];
  EXPECT_EQ(solve_assignment(cost, 3, 2, 2, m), 2u);
  EXPECT_EQ(m[0], 0);
  EXPECT_EQ(m[1], 1);
  EXPECT_EQ(m[2], -1);
  const float only_forbidden[] = {F};
  int k[1];
  EXPECT_EQ(solve_assignment(only_forbidden, 1, 1, 1, k), 0u);
  EXPECT_EQ(k[0], -1);
}

TEST(Assignment, MatchesBruteForceOnRandomFourByFour) {
  std::uint64_t s = 12345;
  auto rnd = [&] {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<float>((s >> 33) % 1000) / 100.0f;
  };
  for (int trial = 0; trial < 50; ++trial) {
    float c[16];
    for (float& v : c) v = rnd();
    int m[4];
    solve_assignment(c, 4, 4, 4, m);
    float got = 0;
    for (int r = 0; r < 4; ++r) got += c[r * 4 + m[r]];
    int perm[4] = {0, 1, 2, 3};
    float best = 1e9f;
    do {
      float t = 0;
      for (int r = 0; r < 4; ++r) t += c[r * 4 + perm[r]];
      best = std::min(best, t);
    } while (std::next_permutation(perm, perm + 4));
    EXPECT_NEAR(got, best, 1e-4f);
  }
}

// Runs two members over people crossing and returns fused id -> set of true persons.
std::map<std::uint64_t, std::set<int>> fused_identities(bool member_swaps_ids) {
  const auto truth = crossing_truth(0.5f);
  StreamSpec a;
  a.tracker = 1;
  a.rate = 120;
  a.sim.noise_position = 0.003;
  StreamSpec b;
  b.tracker = 2;
  b.rate = 30;
  b.latency = 0.05;
  b.sim.noise_position = 0.02;
  b.sim.seed = 3;
  auto fa = make_stream(truth, 2, 5.0, a);
  auto fb = make_stream(truth, 2, 5.0, b);
  if (member_swaps_ids)
    for (auto& f : fb)
      if (f.source_time_ns - kT0 > core::seconds_to_ns(2.5))
        for (std::uint8_t i = 0; i < f.skeleton_count; ++i) f.skeletons[i].id = static_cast<std::uint16_t>(1 - f.skeletons[i].id);
  FusionConfig cfg;
  cfg.members = {MemberConfig{.id = 1}, MemberConfig{.id = 2, .time_offset = 0.05}};
  for (auto& m : cfg.members) m.accuracy = default_accuracy("", {});
  FusionEngine e(cfg);
  std::map<std::uint64_t, std::set<int>> ids;
  core::Frame out;
  for (const auto& f : merge({fa, fb})) {
    e.add_frame(f);
    if (!e.fuse(e.latest_time_ns(), out)) continue;
    const double t = (out.source_time_ns - kT0) * 1e-9;
    for (std::uint8_t i = 0; i < out.skeleton_count; ++i) {
      // Which true person is this fused skeleton? The nearest hips.
      int best = -1;
      float dmin = 1e9f;
      for (int p = 0; p < 2; ++p) {
        core::Skeleton s;
        truth(t, p, s);
        const float d = (s[core::Joint::Hips].position - out.skeletons[i][core::Joint::Hips].position).norm();
        if (d < dmin) {
          dmin = d;
          best = p;
        }
      }
      EXPECT_LT(dmin, 0.1f) << "fused skeleton far from everyone at t=" << t;
      ids[out.skeletons[i].source_id].insert(best);
    }
  }
  return ids;
}

TEST(Association, PeoplePassingAtHalfAMetreKeepTheirFusedIds) {
  const auto ids = fused_identities(false);
  ASSERT_EQ(ids.size(), 2u);
  for (const auto& [id, persons] : ids) EXPECT_EQ(persons.size(), 1u) << "fused id " << id << " swapped";
}

TEST(Association, AMemberSwappingItsOwnIdsMidCrossingDoesNotSwapFusedIds) {
  const auto ids = fused_identities(true);
  ASSERT_EQ(ids.size(), 2u);
  for (const auto& [id, persons] : ids) EXPECT_EQ(persons.size(), 1u) << "fused id " << id << " swapped";
}

TEST(Association, BodiesBeyondTheGateBecomeSeparatePeople) {
  const auto truth = crossing_truth(3.0f);
  StreamSpec a;
  a.tracker = 1;
  a.rate = 60;
  a.people = {0};
  StreamSpec b = a;
  b.tracker = 2;
  b.people = {1};
  FusionConfig cfg;
  cfg.members = {MemberConfig{.id = 1}, MemberConfig{.id = 2}};
  for (auto& m : cfg.members) m.accuracy = default_accuracy("", {});
  FusionEngine e(cfg);
  core::Frame out;
  std::size_t most = 0;
  for (const auto& f : merge({make_stream(truth, 2, 1.0, a), make_stream(truth, 2, 1.0, b)})) {
    e.add_frame(f);
    if (e.fuse(e.latest_time_ns(), out)) most = std::max<std::size_t>(most, out.skeleton_count);
  }
  EXPECT_EQ(most, 2u);
  EXPECT_NE(e.person_of(1, 0), e.person_of(2, 1));
}

}  // namespace
}  // namespace mh::fusion
