// The original MotionHub's XML recordings. The test files are built here from the format the
// original RecordingSession::save() writes (Frames/Frame_N/Skeleton_N/Joint_NAME/position,
// rotation, confidence; frametime per frame), not taken from a real capture.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "record/take_reader.hpp"
#include "take_test_util.hpp"

using namespace mh;

namespace {

std::string joint_xml(std::string_view name, float x, float y, float z, int conf) {
  std::ostringstream o;
  o << "\t\t\t<Joint_" << name << ">\n\t\t\t\t<position>\n\t\t\t\t\t<x>" << x << "</x>\n\t\t\t\t\t<y>" << y
    << "</y>\n\t\t\t\t\t<z>" << z << "</z>\n\t\t\t\t</position>\n\t\t\t\t<rotation>\n\t\t\t\t\t<x>0.000000</x>\n"
    << "\t\t\t\t\t<y>0.707107</y>\n\t\t\t\t\t<z>0.000000</z>\n\t\t\t\t\t<w>0.707107</w>\n\t\t\t\t</rotation>\n"
    << "\t\t\t\t<confidence>" << conf << "</confidence>\n\t\t\t</Joint_" << name << ">\n";
  return o.str();
}

// `frames` frames of `skeletons` skeletons, frame durations 1/30 s (the last 0, as the original writes).
std::string mmh_text(int frames, int skeletons) {
  std::ostringstream o;
  o << "<Frames>\n";
  for (int f = 0; f < frames; ++f) {
    o << "\t<Frame_" << f << ">\n";
    for (int s = 0; s < skeletons; ++s) {
      o << "\t\t<Skeleton_" << s << ">\n";
      for (std::size_t j = 0; j < core::kJointCount; ++j)
        o << joint_xml(core::kJoints[j].name, 0.1f * static_cast<float>(j), 1.0f + 0.01f * static_cast<float>(f),
                       static_cast<float>(s), 3);
      o << "\t\t</Skeleton_" << s << ">\n";
    }
    o << "\t\t<frametime>" << (f + 1 < frames ? "0.033333" : "0.000000") << "</frametime>\n\t</Frame_" << f << ">\n";
  }
  o << "</Frames>\n";
  return o.str();
}

}  // namespace

TEST(LegacyMmh, ReadsFramesSkeletonsJointsAndTiming) {
  const auto t = record::parse_legacy_mmh(mmh_text(3, 2), "a.mmh", 5);
  ASSERT_EQ(t.stream.frames.size(), 3u);
  EXPECT_EQ(t.stream.tracker_id, 5);
  EXPECT_DOUBLE_EQ(t.stream.frames[0].time_s, 0.0);
  EXPECT_NEAR(t.stream.frames[1].time_s, 0.033333, 1e-9);
  EXPECT_NEAR(t.stream.frames[2].time_s, 0.066666, 1e-9);
  EXPECT_EQ(t.stream.frames[1].skeleton_count, 2);
  const auto& s = t.stream.skeletons[t.stream.frames[1].first_skeleton + 1];
  EXPECT_EQ(s.source_id, 1u);
  EXPECT_NEAR(s[core::Joint::Head].position.x(), 2.0f, 1e-6);
  EXPECT_NEAR(s[core::Joint::Head].position.y(), 1.01f, 1e-6);
  EXPECT_NEAR(s[core::Joint::Head].position.z(), 1.0f, 1e-6);
  // The file's (0, 0.707107, 0, 0.707107) is relative to the original's T-pose facing -Z:
  // times a half turn about Y into the hub's convention.
  const Eigen::Quaternionf expected = Eigen::Quaternionf(0.707107f, 0, 0.707107f, 0) * Eigen::Quaternionf(0, 0, 1, 0);
  EXPECT_NEAR(std::abs(s[core::Joint::Head].rotation.dot(expected)), 1.0f, 1e-5);
  EXPECT_EQ(s[core::Joint::Head].confidence, core::Confidence::High);
  EXPECT_TRUE(t.info.clean_close);
  EXPECT_EQ(t.info.format, "mmh");
}

// The original MotionHub's rotations are relative to a T-pose facing -Z: a person in T-pose
// facing +Z was recorded (and streamed to its Unity plug-in, which showed it right) as a
// half turn about Y, (x, y, z, w) = (0, 1, 0, 0), on every joint. That is identity in the
// hub, so the take plays as a T-pose here and through the default mmh-osc stream.
TEST(LegacyMmh, OriginalRotationsRelativeToATposeFacingMinusZBecomeHubRotations) {
  std::string text = mmh_text(1, 1);
  for (std::size_t at = 0; (at = text.find("<y>0.707107</y>", at)) != std::string::npos;) text.replace(at, 15, "<y>1.000000</y>");
  for (std::size_t at = 0; (at = text.find("<w>0.707107</w>", at)) != std::string::npos;) text.replace(at, 15, "<w>0.000000</w>");
  const auto t = record::parse_legacy_mmh(text, "tpose.mmh", 1);
  ASSERT_EQ(t.stream.skeletons.size(), 1u);
  for (std::size_t j = 0; j < core::kJointCount; ++j) {
    SCOPED_TRACE(core::kJoints[j].name);
    EXPECT_NEAR(std::abs(t.stream.skeletons[0].joints[j].rotation.w()), 1.0f, 1e-6f);
  }
}

TEST(LegacyMmh, FileIsRecognisedByContentAndReadableAsATake) {
  mh::testing::TempDir dir;
  const auto p = dir.path / "MMH_2021.mmh";
  { std::ofstream(p) << "<?xml version=\"1.0\"?>\n<!-- MotionHub -->\n" << mmh_text(4, 1); }
  EXPECT_TRUE(record::is_legacy_mmh(p.string()));
  const auto info = record::read_take_info(p.string());
  EXPECT_EQ(info.frames, 4u);
  EXPECT_NEAR(info.duration_s, 0.1, 1e-5);
  const auto s = record::read_stream(p.string(), record::FrameKind::Raw, 2);
  EXPECT_EQ(s.frames.size(), 4u);
}

TEST(LegacyMmh, ErrorsNameTheLineAndTheProblem) {
  auto error_of = [](const std::string& text) {
    try {
      record::parse_legacy_mmh(text, "bad.mmh");
    } catch (const record::TakeError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error_of("<Frames>\n<Frame_0>\n<Skeleton_0>\n<Joint_ELBOW>"), "bad.mmh:4: unknown joint 'ELBOW'");
  EXPECT_EQ(error_of("<Frames>\n<Frame_0>\n<frametime>abc</frametime>"),
            "bad.mmh:3: frametime: expected a number, found 'abc'");
  EXPECT_EQ(error_of(mmh_text(2, 1).substr(0, 300)).substr(0, 8), "bad.mmh:");
  EXPECT_NE(error_of("<!DOCTYPE x [<!ENTITY a 'b'>]><Frames/>").find("DOCTYPE"), std::string::npos);
  EXPECT_NE(error_of("<Take/>").find("expected <Frames>"), std::string::npos);
  EXPECT_NE(error_of("<Frames><Frame_0><Skeleton_0><Joint_HIPS><position><x>nan</x>").find("expected a number"),
            std::string::npos);
  EXPECT_NE(error_of("").find("no <Frames>"), std::string::npos);
  EXPECT_NE(error_of("<Frames><Frame_0></Frames>").find("does not close"), std::string::npos);
}

TEST(LegacyMmh, DeepNestingAndGarbageNeverCrash) {
  std::string deep;
  for (int i = 0; i < 10000; ++i) deep += "<a>";
  EXPECT_THROW(record::parse_legacy_mmh(deep, "deep.mmh"), record::TakeError);
  std::mt19937 rng(11);
  const std::string base = mmh_text(2, 1);
  for (int i = 0; i < 300; ++i) {
    std::string s = base;
    for (int k = 0; k < 5; ++k) s[rng() % s.size()] = static_cast<char>(rng() % 256);
    try {
      record::parse_legacy_mmh(s, "fuzz.mmh");
    } catch (const record::TakeError&) {
    }
  }
}

// Found by fuzz_legacy_mmh: a value finite as a double but not as a float (1e300) became an
// infinite position, and a huge rotation component a NaN rotation, both handed to playback.
// They are refused with the line, like any other bad number.
TEST(LegacyMmh, ValuesBeyondTheFloatRangeAreRefusedNotMadeInfinite) {
  const std::string good = mmh_text(1, 1);
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const auto at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return s.replace(at, from.size(), to);
  };
  auto error_of = [](const std::string& text) {
    try {
      record::parse_legacy_mmh(text, "bad.mmh");
    } catch (const record::TakeError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error_of(replaced("<y>1</y>", "<y>1e300</y>")), "bad.mmh:7: position.y: out of range (at most 10 km)");
  EXPECT_EQ(error_of(replaced("<w>0.707107</w>", "<w>1e30</w>")),
            "bad.mmh:14: rotation.w: out of range (a quaternion component)");
  EXPECT_EQ(error_of(good), "no error");
}
