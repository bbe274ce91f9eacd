// `tubempc config [CONFIG]` (src/app/config_command.cpp): the scenario with every key resolved,
// the config.toml `tubempc run` writes, without running it.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/scenario/config_keys.hpp"

namespace {

namespace fs = std::filesystem;
using tubempc::ScenarioConfig;
using tubempc::testing::runApp;

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + "\n";
  return s;
}

std::string readFile(const fs::path& path) { return tubempc::testing::readFile(path.string()); }

// One folder per test: ctest runs the tests of a binary as parallel processes.
struct TempDir {
  fs::path path = fs::temp_directory_path() /
                  ("tubempc_config_command_" +
                   std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
  TempDir() {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

// The embedded default, every model's scenario file and a two-key file: the printed text spells
// out every key and parses back to the scenario it was printed from.
TEST(ConfigCommand, PrintsEveryKeyAndParsesBackToTheSameScenario) {
  const TempDir dir;
  std::ofstream(dir.path / "short.toml") << "[model]\nname = \"cstr\"\n[sim]\nruns = 7\n";
  std::vector<std::string> files{"", (dir.path / "short.toml").string()};
  for (const std::string& m : tubempc::testing::modelsWithScenarioFiles())
    files.push_back(std::string(TUBEMPC_SOURCE_DIR) + "/models/" + m + "/scenario.toml");
  for (const std::string& f : files) {
    SCOPED_TRACE(f.empty() ? "the embedded default" : f);
    const auto c = runApp("config " + f);
    ASSERT_EQ(c.status, 0) << c.out;
    const ScenarioConfig given = f.empty() ? tubempc::defaultScenario() : tubempc::loadScenario(f);
    EXPECT_EQ(c.out, tubempc::toToml(given));
    EXPECT_TRUE(tubempc::keysMissingFrom(c.out, "printed").empty())
        << join(tubempc::keysMissingFrom(c.out, "printed"));
    const ScenarioConfig back = tubempc::parseScenario(c.out, "printed");
    EXPECT_TRUE(tubempc::differingKeys(back, given).empty())
        << join(tubempc::differingKeys(back, given));
  }
  // Not the default printed for every file: the short one's model and its one change.
  const ScenarioConfig s =
      tubempc::parseScenario(runApp("config " + files[1]).out, "printed short.toml");
  EXPECT_EQ(s.model.name, "cstr");
  EXPECT_EQ(s.sim.runs, 7);
}

// What it prints is the config.toml of a run of the same file.
TEST(ConfigCommand, PrintsTheConfigTomlThatRunWrites) {
  const TempDir dir;
  const fs::path cfg = dir.path / "pendulum.toml";
  std::ofstream(cfg) << "[model]\nname = \"pendulum\"\n[sim]\nruns = 1\n";
  const auto run = runApp("run " + cfg.string() + " --controller ce -q --no-figures --out " +
                          (dir.path / "out").string());
  ASSERT_EQ(run.status, 0) << run.out;
  const auto c = runApp("config " + cfg.string());
  ASSERT_EQ(c.status, 0) << c.out;
  EXPECT_EQ(c.out, readFile(dir.path / "out" / "config.toml"));
}

TEST(ConfigCommand, BadInputExitsWithStatus2) {
  const TempDir dir;
  const std::string missing = (dir.path / "missing.toml").string();
  auto c = runApp("config " + missing);
  EXPECT_EQ(c.status, 2) << c.out;
  EXPECT_EQ(c.out, "error: " + missing + ": no such file\n");
  c = runApp("config " + dir.path.string());
  EXPECT_EQ(c.status, 2) << c.out;
  EXPECT_NE(c.out.find("is a directory, not a scenario file"), std::string::npos) << c.out;
  std::ofstream(dir.path / "typo.toml") << "[sim]\nrunz = 3\n";
  c = runApp("config " + (dir.path / "typo.toml").string());
  EXPECT_EQ(c.status, 2) << c.out;
  EXPECT_NE(c.out.find("typo.toml: sim.runz: unknown key (did you mean sim.runs?)"),
            std::string::npos)
      << c.out;
  c = runApp("config a.toml b.toml");  // one scenario at a time
  EXPECT_EQ(c.status, 2) << c.out;
}

}  // namespace
