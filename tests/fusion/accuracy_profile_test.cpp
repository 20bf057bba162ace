// Accuracy profiles declared on tracker types: they reach a fusion group through the hub,
// a member whose type declares none is warned about and shown with the default in status,
// and the built-in types keep the weights fusion used to hold in a table of type names.
#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

#include "core/registry.hpp"
#include "fusion/fusion.hpp"
#include "fusion_test_util.hpp"
#include "hub/hub.hpp"

void mh_register_tracker_synthetic(mh::core::Registry& r);
void mh_register_processor_fusion(mh::core::Registry& r);

namespace mh::fusion {
namespace {

using core::AccuracyProfile;
using core::Joint;

// Captures what is logged through spdlog's default logger (where plug-in factories warn)
// while it lives.
class CapturedWarnings {
 public:
  CapturedWarnings() : sink_(std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(64)), saved_(spdlog::default_logger()) {
    spdlog::set_default_logger(std::make_shared<spdlog::logger>("capture", sink_));
  }
  ~CapturedWarnings() { spdlog::set_default_logger(saved_); }
  std::vector<std::string> lines() const { return sink_->last_formatted(); }

 private:
  std::shared_ptr<spdlog::sinks::ringbuffer_sink_mt> sink_;
  std::shared_ptr<spdlog::logger> saved_;
};

const nlohmann::json* member_status(const nlohmann::json& status, core::TrackerId group, core::TrackerId member) {
  for (const auto& t : status.at("trackers"))
    if (t.at("id") == group)
      for (const auto& m : t.at("info").at("members"))
        if (m.at("id") == member) return &m;
  return nullptr;
}

TEST(FusionAccuracyProfile, ATypesDeclaredProfileReachesTheGroupAndAnUndeclaredTypeIsReported) {
  core::Registry reg;
  mh_register_tracker_synthetic(reg);
  mh_register_processor_fusion(reg);
  // Two more types built like synthetic: one declares a distinctive profile, one none.
  const AccuracyProfile precise = AccuracyProfile::uniform(7.0f, 3.0f).set_position({Joint::HandL}, 9.0f);
  auto with_profile = *reg.trackers.find("synthetic");
  with_profile.id = "precise";
  with_profile.accuracy = precise;
  reg.trackers.add(with_profile);
  auto without = *reg.trackers.find("synthetic");
  without.id = "plain";
  without.accuracy.reset();
  reg.trackers.add(without);

  auto log = std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::null_sink_mt>());
  hub::Hub hub(reg, hub::HubOptions{}, core::FactoryEnv{}, log);
  hub.add_tracker(hub::TrackerConfig{.id = 1, .type = "precise", .params = {{"people", 1}}}, false);
  hub.add_tracker(hub::TrackerConfig{.id = 2, .type = "plain", .params = {{"people", 1}}}, false);
  CapturedWarnings warnings;
  hub.add_processor(hub::TrackerConfig{.id = 50, .type = "fusion", .params = {{"members", {1, 2}}}});

  const auto status = hub.status();
  const auto* declared = member_status(status, 50, 1);
  const auto* undeclared = member_status(status, 50, 2);
  ASSERT_TRUE(declared && undeclared) << status.dump(2);
  EXPECT_EQ(declared->at("type"), "precise");
  EXPECT_EQ(declared->at("accuracy_profile"), "declared by the type");
  EXPECT_EQ(declared->at("accuracy"), precise.to_json());
  EXPECT_EQ(declared->at("accuracy").at("position").at("HAND_L"), 9.0);
  EXPECT_EQ(undeclared->at("type"), "plain");
  EXPECT_EQ(undeclared->at("accuracy_profile"), "default (weight 1)");
  EXPECT_EQ(undeclared->at("accuracy"), AccuracyProfile::neutral().to_json());

  const auto lines = warnings.lines();
  ASSERT_EQ(lines.size(), 1u) << "one warning, for the undeclared type only";
  EXPECT_NE(lines[0].find("type 'plain' declares no accuracy profile"), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find("default accuracy 1"), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find("warning"), std::string::npos) << lines[0];
}

TEST(FusionAccuracyProfile, AMemberWithoutATypeIsWarnedAboutToo) {
  FusionConfig c = parse_fusion_config({{"members", {3}}}, testing::builtin_accuracy());
  EXPECT_FALSE(c.members[0].accuracy_declared);
  const auto w = accuracy_warnings(c);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("member tracker 3 has no known type"), std::string::npos) << w[0];
  EXPECT_TRUE(accuracy_warnings(parse_fusion_config({{"members", {3}}, {"member_types", {{"3", "natnet"}}}},
                                                    testing::builtin_accuracy()))
                  .empty());
}

TEST(FusionAccuracyProfile, BuiltInTypesKeepTheWeightsFusionHeldByTypeName) {
  const auto p = testing::builtin_accuracy();
  auto pos = [&](const std::string& type, Joint j) { return p.at(type).position[core::index(j)]; };
  auto rot = [&](const std::string& type, Joint j) { return p.at(type).rotation[core::index(j)]; };
  for (const std::string depth : {"azure-kinect-json"}) {  // azure-kinect too where its SDK is built
    EXPECT_EQ(pos(depth, Joint::Hips), 1.0f);
    EXPECT_EQ(pos(depth, Joint::ForearmR), 0.6f);
    EXPECT_EQ(pos(depth, Joint::HandL), 0.25f);
    EXPECT_EQ(pos(depth, Joint::ToeR), 0.4f);
    EXPECT_EQ(rot(depth, Joint::Chest), 0.5f);
    EXPECT_EQ(rot(depth, Joint::HandR), 0.1f);
    EXPECT_EQ(rot(depth, Joint::FootL), 0.2f);
  }
  if (p.count("azure-kinect")) {
    EXPECT_EQ(p.at("azure-kinect"), p.at("azure-kinect-json"));
  }
  EXPECT_EQ(p.at("natnet"), AccuracyProfile::uniform(10.0f, 4.0f).set_position({Joint::HandL, Joint::HandR}, 20.0f));
  EXPECT_EQ(p.at("xsens"), AccuracyProfile::uniform(0.5f, 4.0f));
  EXPECT_EQ(p.at("vmc"),
            AccuracyProfile::uniform(0.5f, 1.0f).set_position({Joint::HandL, Joint::HandR, Joint::Head}, 2.0f));
  for (const std::string neutral : {"bvh", "mmh-osc", "synthetic", "take"})
    EXPECT_EQ(p.at(neutral), AccuracyProfile::neutral()) << neutral;
}

TEST(FusionAccuracyProfile, JsonNamesTheCommonWeightAsDefaultAndEveryJointThatDiffers) {
  const auto j = AccuracyProfile::uniform(1.0f, 0.5f).set_position({Joint::HandL, Joint::HandR}, 0.6f).to_json();
  EXPECT_EQ(j, nlohmann::json::parse(R"({"position": {"default": 1.0, "HAND_L": 0.6, "HAND_R": 0.6},
                                          "rotation": {"default": 0.5}})"));
}

}  // namespace
}  // namespace mh::fusion
