// `tubempc doctor` (docs/doctor.md): ok on every shipped scenario, and on scenarios made to fail
// (a W too large, a delay below the latency, a backup set no tube reaches) a failure with its
// cause, each checked against what the real command then does.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "test_util.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using tubempc::testing::readFile;
using tubempc::testing::runApp;

const std::string kSource = TUBEMPC_SOURCE_DIR;

fs::path scratch(const std::string& name) {
  const fs::path p = fs::path(::testing::TempDir()) / ("tubempc_doctor_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// A model's scenario file with each `from` replaced by its `to` (whole lines), written to dir.
std::string scenarioWith(const fs::path& dir, const std::string& model,
                         const std::vector<std::pair<std::string, std::string>>& edits) {
  std::string text = readFile(kSource + "/models/" + model + "/scenario.toml");
  for (const auto& [from, to] : edits) {
    const auto at = text.find("\n" + from + "\n");
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at + 1, from.size(), to);
  }
  const fs::path p = dir / "scenario.toml";
  std::ofstream(p) << text;
  return p.string();
}

std::string pendulumWith(const fs::path& dir, const std::string& from, const std::string& to) {
  return scenarioWith(dir, "pendulum", {{from, to}});
}

struct Doctor {
  int status;
  json j;
  std::string out;
};

Doctor doctor(const std::string& config) {
  const auto r = runApp("doctor " + config + " --json");
  Doctor d{r.status, json::object(), r.out};
  try {
    d.j = json::parse(r.out);
  } catch (const json::exception&) {
    ADD_FAILURE() << "doctor --json printed no JSON:\n" << r.out;
  }
  return d;
}

// The finding `check` of a doctor's JSON (an empty object when it has none).
json finding(const Doctor& d, const std::string& check) {
  for (const json& f : d.j.value("findings", json::array()))
    if (f.at("check") == check) return f;
  return json::object();
}

}  // namespace

TEST(Doctor, SaysOkOnEveryShippedScenario) {
  std::vector<std::string> configs;
  for (const std::string& m : tubempc::testing::modelsWithScenarioFiles())
    configs.push_back(kSource + "/models/" + m + "/scenario.toml");
  configs.push_back(kSource + "/examples/quadrotor.toml");
  for (const std::string& c : configs) {
    const Doctor d = doctor(c);
    // The latency is this machine's: a host too busy for the scenario's tube.delay is a
    // failure the doctor must report, and then the measurement it printed must show it.
    const json lat = finding(d, "latency");
    const bool hostTooSlow = lat.value("status", "") == "fail";
    if (hostTooSlow) {
      EXPECT_GT(d.j.at("latency_s").at("p99").get<double>(),
                d.j.at("latency_s").at("delay").get<double>())
          << c;
      std::cout << "note: " << c << ": " << lat.at("message").get<std::string>() << "\n";
    }
    for (const json& f : d.j.value("findings", json::array()))
      if (f.at("check") != "latency") EXPECT_NE(f.at("status"), "fail") << c << "\n" << f.dump();
    EXPECT_EQ(d.status, hostTooSlow ? 1 : 0) << c << "\n" << d.out;
    EXPECT_EQ(d.j.at("verdict"), hostTooSlow ? "fail" : "ok") << c;
    EXPECT_EQ(d.j.at("start").at("certified"), true) << c;
    EXPECT_GE(d.j.at("disturbance_scale").at("largest").get<double>(), 1.0) << c;
    EXPECT_LT(d.j.at("seconds").get<double>(), 120.0) << c;  // seconds, not minutes
  }
}

TEST(Doctor, PredictsATooLargeDisturbanceAndTheLargestThatWorks) {
  const fs::path dir = scratch("w");
  const std::string cfg = pendulumWith(dir, "w_max = 0.5", "w_max = 6.0");
  const Doctor d = doctor(cfg);
  EXPECT_EQ(d.status, 1) << d.out;
  const json start = finding(d, "start tube");
  EXPECT_EQ(start.value("status", ""), "fail") << d.out;
  EXPECT_NE(start.value("message", "").find("W is too large"), std::string::npos) << d.out;
  const double s = d.j.at("disturbance_scale").at("largest");
  EXPECT_GT(s, 0.3);
  EXPECT_LT(s, 1.0);
  // The real run cannot start either.
  const auto run = runApp("run " + cfg + " --runs 1 --controller tube -q --no-figures --out " +
                          (dir / "run").string());
  EXPECT_EQ(run.status, 2) << run.out;
  EXPECT_NE(run.out.find("cannot start a tube from x0"), std::string::npos) << run.out;
  // The setting it suggests does start, and holds.
  const std::string keys = d.j.at("disturbance_scale").at("keys").at(0);
  std::smatch m;
  ASSERT_TRUE(std::regex_match(keys, m, std::regex("model\\.w_max = ([0-9.e+-]+)"))) << keys;
  const std::string fixed = pendulumWith(dir, "w_max = 0.5", "w_max = " + m[1].str());
  const auto ok = runApp("run " + fixed + " --runs 1 --controller tube -q --no-figures --out " +
                         (dir / "fixed").string());
  EXPECT_EQ(ok.status, 0) << ok.out;
}

// A start that fails only for want of the invariant set (the target on the constraint: none
// exists there) is not blamed on W: the doctor says the start tube exists without the set.
TEST(Doctor, AStartThatOnlyTheSetBlocksIsNotBlamedOnW) {
  const fs::path dir = scratch("set-only");
  const std::string cfg = pendulumWith(dir, "xref = [0.9, 0.0]", "xref = [1.1, 0.0]");
  const Doctor d = doctor(cfg);
  EXPECT_EQ(d.status, 1) << d.out;
  const std::string message = finding(d, "start tube").value("message", "");
  EXPECT_EQ(message.find("W is too large"), std::string::npos) << d.out;
  EXPECT_NE(message.find("exists without the terminal set"), std::string::npos) << d.out;
  EXPECT_TRUE(d.j.at("disturbance_scale").at("set_only").get<bool>());
  EXPECT_GT(d.j.at("disturbance_scale").at("largest").get<double>(), 1.0);
  // Without the set the real run starts and holds, as the doctor says.
  std::string text = readFile(cfg);
  const std::string from = "terminal_set = \"backup\"";
  const auto at = text.find("\n" + from + "\n");
  ASSERT_NE(at, std::string::npos);
  text.replace(at + 1, from.size(), "terminal_set = \"none\"");
  const fs::path none = dir / "none.toml";
  std::ofstream(none) << text;
  const auto run = runApp("run " + none.string() + " --runs 1 --controller tube -q --no-figures " +
                          "--out " + (dir / "run").string());
  EXPECT_EQ(run.status, 0) << run.out;
}

// A start that fails for the start tube's size, not for W: the chemostat started at a low
// dilution rate, where Monod's curvature is large. The doctor names the tube.eps that starts,
// and the real run starts with it and not without.
TEST(Doctor, AStartTubeOfTheWrongSizeIsNamedWithTheEpsThatStarts) {
  const fs::path dir = scratch("eps");
  const std::vector<std::pair<std::string, std::string>> task = {
      {"S_max = 0.81", "S_max = 0.32"},
      {"w_1 = 0.03", "w_1 = 0.01"},
      {"w_2 = 0.06", "w_2 = 0.02"},
      {"x0 = [4.766666666667, 0.466666666667]", "x0 = [4.975, 0.05]"},
      {"xref = [4.6, 0.8]", "xref = [4.85, 0.3]"}};
  const std::string cfg = scenarioWith(dir, "chemostat", task);
  const Doctor d = doctor(cfg);
  EXPECT_EQ(d.status, 1) << d.out;
  const std::string message = finding(d, "start tube").value("message", "");
  EXPECT_NE(message.find("not the disturbance, but the start tube's size: set tube.eps = "),
            std::string::npos)
      << d.out;
  const json eps = d.j.at("start").at("eps_that_starts");
  ASSERT_TRUE(eps.is_number()) << d.out;
  const auto run = runApp("run " + cfg + " --runs 1 --controller tube -q --no-figures --out " +
                          (dir / "run").string());
  EXPECT_EQ(run.status, 2) << run.out;
  EXPECT_NE(run.out.find("cannot start a tube from x0"), std::string::npos) << run.out;
  std::ostringstream to;
  to << "eps = " << std::setprecision(17) << eps.get<double>();
  auto fixed = task;
  fixed.emplace_back("eps = 0.003", to.str());
  const auto ok =
      runApp("run " + scenarioWith(dir, "chemostat", fixed) +
             " --runs 1 --controller tube -q --no-figures --out " + (dir / "fixed").string());
  EXPECT_EQ(ok.status, 0) << ok.out;  // starts, and holds
}

TEST(Doctor, PredictsADelayBelowTheLatencyAndRealtimeThenPublishesNothing) {
  const fs::path dir = scratch("delay");
  const std::string cfg = pendulumWith(dir, "delay = 0.01", "delay = 0.0002");
  const Doctor d = doctor(cfg);
  EXPECT_EQ(d.status, 1) << d.out;
  const json lat = finding(d, "latency");
  EXPECT_EQ(lat.value("status", ""), "fail") << d.out;
  EXPECT_NE(lat.value("message", "").find("Set tube.delay = "), std::string::npos) << d.out;
  // In real time every tube comes too late to be handed over.
  const auto rt = runApp("realtime " + cfg + " --duration 1 --json");
  const json r = json::parse(rt.out, nullptr, false);
  ASSERT_FALSE(r.is_discarded()) << rt.out;
  EXPECT_EQ(r.at("published"), 0) << rt.out;
  EXPECT_GT(r.at("deadline_misses").get<int>(), 0) << rt.out;
  // ... and it says so: a collapse, not "ok", although the plant stayed safe.
  EXPECT_EQ(rt.status, 1) << rt.out;
  EXPECT_FALSE(r.at("ok").get<bool>());
  EXPECT_NE(r.at("verdict").get<std::string>().find("COLLAPSED: the high level published 0 of "),
            std::string::npos)
      << rt.out;
}

TEST(Doctor, PredictsABackupSetNoTubeReaches) {
  const fs::path dir = scratch("set");
  const std::string cfg =
      pendulumWith(dir, "terminal_set_radius = 0.2", "terminal_set_radius = 0.005");
  const Doctor d = doctor(cfg);
  EXPECT_EQ(d.status, 1) << d.out;
  EXPECT_EQ(finding(d, "terminal set").value("status", ""), "fail") << d.out;
  EXPECT_EQ(d.j.at("terminal").at("ending_in_set"), 0);
  // The real campaign: no tube ends in the set, so the set never carries the plant.
  const fs::path out = dir / "run";
  const auto run =
      runApp("run " + cfg + " --runs 4 --controller tube -q --no-figures --out " + out.string());
  EXPECT_EQ(run.status, 0) << run.out;
  const json t = json::parse(readFile((out / "summary.json").string())).at("tube");
  EXPECT_EQ(t.at("tubes_ending_in_terminal_set"), 0) << t.dump();
  EXPECT_EQ(t.at("terminal_set_steps"), 0);
}

TEST(Doctor, BadInputExitsWithStatus2) {
  EXPECT_EQ(runApp("doctor /no/such/file.toml").status, 2);
  const fs::path dir = scratch("bad");
  EXPECT_EQ(
      runApp("doctor " + pendulumWith(dir, "[tube]\nenabled = true", "[tube]\nenabled = false"))
          .status,
      2);
  EXPECT_EQ(runApp("doctor --runs 0").status, 2);
}
