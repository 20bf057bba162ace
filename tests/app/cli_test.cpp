// The motionhub executable's contract: exit codes, messages, no file touched on errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <unistd.h>

#include "support/motionhub_command.hpp"

namespace {

using mh::testing::run_motionhub;

std::filesystem::path write_temp(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / ("mh_cli_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto p = dir / name;
  std::ofstream(p) << text;
  return p;
}

TEST(Cli, VersionPrintsTheVersion) {
  const auto r = run_motionhub("--version");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("motionhub "), std::string::npos);
}

TEST(Cli, BadConfigExitsWithTwoAndNamesFileLineKey) {
  const auto p = write_temp("bad.toml", "[hub]\nskeleton_timeout = \"soon\"\n");
  const auto before = std::filesystem::last_write_time(p);
  for (const char* sub : {"validate", "run"}) {
    const auto r = run_motionhub(std::string(sub) + " " + p.string());
    EXPECT_EQ(r.code, 2) << sub << ": " << r.out;
    EXPECT_NE(r.out.find(p.string() + ":2: hub.skeleton_timeout"), std::string::npos) << r.out;
  }
  EXPECT_EQ(std::filesystem::last_write_time(p), before) << "a bad config is never rewritten";
}

TEST(Cli, MissingConfigFileExitsWithTwo) {
  const auto r = run_motionhub("validate /nonexistent/motionhub.toml");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("cannot open"), std::string::npos);
}

TEST(Cli, UnknownSubcommandOrFlagIsAUsageError) {
  EXPECT_NE(run_motionhub("frobnicate").code, 0);
  EXPECT_NE(run_motionhub("run --no-such-flag").code, 0);
}

// Regression: a bad host was reported under the key "port".
TEST(Cli, BadListenAddressIsReportedUnderTheKeyThatHoldsIt) {
  const std::pair<const char*, const char*> cases[] = {
      {"mmh-osc", "host"}, {"vmc", "host"}, {"xsens", "host"}, {"natnet", "local_address"}};
  for (const auto& [type, key] : cases) {
    const auto p = write_temp(std::string("host_") + type + ".toml",
                              std::string("[[tracker]]\nid = 1\ntype = \"") + type + "\"\n" + key +
                                  " = \"no-such-host.invalid\"\n");
    const auto r = run_motionhub("validate " + p.string());
    EXPECT_EQ(r.code, 2) << type << ": " << r.out;
    EXPECT_NE(r.out.find(p.string() + ":4: tracker 1: " + key + ": "), std::string::npos) << type << ": " << r.out;
  }
}

// Regression: "file = '/etc'" for a bvh tracker said "file larger than 2048 MiB".
TEST(Cli, DirectoryGivenAsAFileIsReportedAsADirectory) {
  const auto dir = std::filesystem::temp_directory_path().string();
  const std::pair<const char*, const char*> cases[] = {
      {"bvh", "expected a BVH file"}, {"take", "expected a take file"}, {"azure-kinect-json", "expected a k4abt JSON file"}};
  for (const auto& [type, expected] : cases) {
    const auto p = write_temp(std::string("dir_") + type + ".toml",
                              std::string("[[tracker]]\nid = 1\ntype = \"") + type + "\"\nfile = \"" + dir + "\"\n");
    const auto r = run_motionhub("validate " + p.string());
    EXPECT_EQ(r.code, 2) << type << ": " << r.out;
    EXPECT_NE(r.out.find("tracker 1: file: '" + dir + "' is a directory, " + expected), std::string::npos)
        << type << ": " << r.out;
    EXPECT_EQ(r.out.find("larger than"), std::string::npos) << r.out;
  }
  const auto r = run_motionhub("validate " + dir);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("is a directory, expected a TOML configuration file"), std::string::npos) << r.out;
}

TEST(Cli, OutputWithAnUnresolvableHostIsFoundByValidateAtItsLine) {
  const auto p = write_temp("out_host.toml", "[[output]]\ntype = \"mmh-osc\"\nhost = \"no-such-host.invalid\"\n");
  const auto r = run_motionhub("validate " + p.string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find(p.string() + ":3: output mmh-osc: host: "), std::string::npos) << r.out;
}

// Finding 9: record's warning about a busy 8080 told users to pass --http, which it lacked.
TEST(Cli, RecordTakesTheControlServerOptionsOfRun) {
  const auto run_help = run_motionhub("run --help").out;
  const auto record_help = run_motionhub("record --help").out;
  for (const char* opt : {"--http", "--token", "--web-root"}) {
    EXPECT_NE(run_help.find(opt), std::string::npos) << opt;
    EXPECT_NE(record_help.find(opt), std::string::npos) << opt << "\n" << record_help;
  }
}

TEST(Cli, TrackersListsTypesAsJson) {
  const auto r = run_motionhub("trackers --json");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("\"trackers\""), std::string::npos);
  EXPECT_NE(r.out.find("\"outputs\""), std::string::npos);
}

// The tracker types `motionhub trackers --json` lists, parsed.
nlohmann::json tracker_types_json() {
  const auto r = run_motionhub("trackers --json");
  EXPECT_EQ(r.code, 0) << r.out;
  const auto start = r.out.find('{');
  if (start == std::string::npos) return nlohmann::json::array();
  return nlohmann::json::parse(r.out.substr(start)).at("trackers");
}

TEST(Cli, TrackersJsonListsAFusionAccuracyProfileForEveryTrackerType) {
  const auto types = tracker_types_json();
  ASSERT_GE(types.size(), 8u);
  for (const auto& t : types) {
    const auto& a = t.value("accuracy", nlohmann::json());
    ASSERT_TRUE(a.is_object()) << t.at("id") << " declares no accuracy profile";
    for (const char* kind : {"position", "rotation"}) {
      ASSERT_TRUE(a.contains(kind) && a.at(kind).contains("default")) << t.at("id") << " " << a.dump();
      for (auto it = a.at(kind).begin(); it != a.at(kind).end(); ++it)
        EXPECT_TRUE(it->is_number() && it->get<double>() > 0) << t.at("id") << " " << kind << "." << it.key();
    }
  }
}

// The first column of README.md's tracker table (the rows after "| type | what |").
std::set<std::string> readme_tracker_table_types() {
  std::ifstream in(std::string(MH_TEST_DATA_DIR) + "/../../README.md");
  std::set<std::string> ids;
  std::string line;
  bool in_table = false;
  while (std::getline(in, line)) {
    if (line.rfind("| type | what |", 0) == 0) {
      in_table = true;
      continue;
    }
    if (!in_table) continue;
    if (line.rfind("|", 0) != 0) break;
    const auto a = line.find('`'), b = line.find('`', a + 1);
    if (a != std::string::npos && b != std::string::npos && line.find('|', 1) > b) ids.insert(line.substr(a + 1, b - a - 1));
  }
  return ids;
}

TEST(Cli, ReadmeTrackerTableHasARowForEveryRegisteredTrackerType) {
  const auto table = readme_tracker_table_types();
  ASSERT_FALSE(table.empty()) << "no tracker table (| type | what | ...) in README.md";
  const auto types = tracker_types_json();
  ASSERT_FALSE(types.empty());
  for (const auto& t : types)
    EXPECT_TRUE(table.count(t.at("id").get<std::string>())) << t.at("id") << " has no row in README.md's tracker table";
}

}  // namespace
