// The fusion processor type's factory: member types come from the hub's trackers unless
// the config names them.
#include <gtest/gtest.h>

#include "core/registry.hpp"
#include "fusion/fusion_processor.hpp"
#include "fusion_test_util.hpp"

void mh_register_processor_fusion(mh::core::Registry& r);

namespace mh::fusion {
namespace {

std::unique_ptr<core::Processor> create(const nlohmann::json& params, const core::FactoryEnv& env) {
  core::Registry reg;
  mh_register_processor_fusion(reg);
  return reg.processors.find("fusion")->create(core::Params(params), env);
}

TEST(FusionProcessorFactory, MemberTypesDefaultToTheHubTrackersTypes) {
  core::FactoryEnv env;
  env.tracker_types = {{1, "azure-kinect-json"}, {2, "natnet"}, {3, "synthetic"}};
  env.tracker_accuracy = testing::builtin_accuracy();  // as the hub sets it
  auto p = create({{"members", {1, 2}}}, env);
  const auto& members = dynamic_cast<FusionProcessor&>(*p).engine().config().members;
  ASSERT_EQ(members.size(), 2u);
  EXPECT_EQ(members[0].type, "azure-kinect-json");
  EXPECT_EQ(members[1].type, "natnet");
  // The per-type defaults follow: marker hands outweigh depth-camera hands.
  const auto hand = core::index(core::Joint::HandL);
  EXPECT_EQ(members[0].accuracy.position[hand], default_accuracy("azure-kinect-json", env.tracker_accuracy).position[hand]);
  EXPECT_GT(members[1].accuracy.position[hand], members[0].accuracy.position[hand]);
}

TEST(FusionProcessorFactory, AnExplicitMemberTypeWinsAndUnknownMembersStayUntyped) {
  core::FactoryEnv env;
  env.tracker_types = {{1, "azure-kinect-json"}};
  auto p = create({{"members", {1, 7}}, {"member_types", {{"1", "xsens"}}}}, env);
  const auto& members = dynamic_cast<FusionProcessor&>(*p).engine().config().members;
  EXPECT_EQ(members[0].type, "xsens");
  EXPECT_EQ(members[1].type, "");  // tracker 7 was not in the hub when the group was made
}

TEST(FusionProcessorFactory, WithMemberTypesLeavesMalformedParamsForTheValidator) {
  const nlohmann::json bad = {{"members", "not a list"}};
  EXPECT_EQ(with_member_types(bad, {{1, "natnet"}}), bad);
}

}  // namespace
}  // namespace mh::fusion
