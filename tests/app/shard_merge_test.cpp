// `tubempc run --shard I/N` and `tubempc merge` (docs/run.md, "Campaigns on many machines"):
// a campaign run in shards and merged gives the unsplit run's results (every figure that is
// not a wall-clock time equal, every CSV byte for byte), the merged timings are the
// percentiles of the samples the shards stored, and merge refuses what is not one campaign.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "test_util.hpp"
#include "tubempc/core/stats.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using tubempc::testing::runApp;

const std::string kPendulum = std::string(TUBEMPC_SOURCE_DIR) + "/models/pendulum/scenario.toml";

fs::path scratch(const std::string& name) {
  const fs::path p = fs::path(::testing::TempDir()) / ("tubempc_shard_" + name);
  fs::remove_all(p);
  return p;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The summary without what measures wall-clock time or how the work was split.
json withoutTimings(json j) {
  if (!j.is_object()) return j;
  json out = json::object();
  for (auto& [k, v] : j.items()) {
    const bool timing = k.ends_with("_us") || k.ends_with("_ns") || k == "elapsed_s" ||
                        k == "jobs" || k == "merged_shards";
    if (!timing) out[k] = withoutTimings(v);
  }
  return out;
}

TEST(ShardMerge, MergedShardsEqualTheUnsplitRun) {
  const fs::path whole = scratch("whole"), merged = scratch("merged");
  const std::string common = " --runs 5 --no-figures -q ";
  const auto w = runApp("run " + kPendulum + common + "--jobs 2 --out " + whole.string());
  ASSERT_EQ(w.status, 0) << w.out;
  std::vector<fs::path> shards;
  for (int i = 0; i < 3; ++i) {  // 5 runs in 3 shards: runs 0, 1-2, 3-4
    shards.push_back(scratch("part" + std::to_string(i)));
    const auto s = runApp("run " + kPendulum + common + "--jobs 1 --shard " + std::to_string(i) +
                          "/3 --out " + shards.back().string());
    ASSERT_EQ(s.status, 0) << s.out;
    EXPECT_TRUE(fs::exists(shards.back() / "partial.json"));
    EXPECT_FALSE(fs::exists(shards.back() / "summary.json")) << "a shard writes only its part";
  }
  // Out of order, and shard 1 by its file: the order of the arguments does not matter.
  const auto m =
      runApp("merge " + shards[2].string() + " " + (shards[1] / "partial.json").string() + " " +
             shards[0].string() + " --no-figures --out " + merged.string());
  ASSERT_EQ(m.status, 0) << m.out;
  const json a = json::parse(slurp(whole / "summary.json"));
  const json b = json::parse(slurp(merged / "summary.json"));
  EXPECT_EQ(b.at("merged_shards"), 3);
  EXPECT_EQ(withoutTimings(a), withoutTimings(b));
  EXPECT_EQ(a.at("tube").at("tracking_cost_per_run"), b.at("tube").at("tracking_cost_per_run"));
  for (const char* f : {"trajectories_ce.csv", "trajectories_tube.csv", "tubes.csv", "config.toml"})
    EXPECT_EQ(slurp(whole / f), slurp(merged / f)) << f;

  // The merged RTI and sample timings are the percentiles of the shards' stored samples, read
  // back here from the partial files (the merge is exact: nothing is re-measured or averaged).
  for (const char* c : {"ce", "tube"}) {
    std::vector<double> rti, sample;
    for (const fs::path& s : shards) {
      const json p = json::parse(slurp(s / "partial.json"));
      for (const json& r : p.at(c).at("runs")) {
        for (const json& i : r.at("rti")) rti.push_back(i[7].get<double>() + i[9].get<double>());
        for (const json& t : r.at("sample_us")) sample.push_back(t.get<double>());
      }
    }
    const auto pr = tubempc::percentiles(rti);
    EXPECT_EQ(b.at(c).at("rti_us").at("median").get<double>(), pr.median) << c;
    EXPECT_EQ(b.at(c).at("rti_us").at("p99").get<double>(), pr.p99) << c;
    EXPECT_EQ(b.at(c).at("rti_us").at("max").get<double>(), pr.max) << c;
    EXPECT_EQ(static_cast<std::size_t>(b.at(c).at("rtis").get<int>()), rti.size()) << c;
    if (b.at(c).contains("sample_us"))
      EXPECT_EQ(b.at(c).at("sample_us").at("p99").get<double>(), tubempc::percentiles(sample).p99);
  }
}

TEST(ShardMerge, MergeRefusesWhatIsNotOneCampaign) {
  const std::string common = " --runs 2 --controller tube --no-figures -q ";
  std::vector<std::string> d;
  for (int i = 0; i < 3; ++i) {  // 2 runs in 3 shards: shard 0 has only the nominal run
    d.push_back(scratch("refuse" + std::to_string(i)).string());
    ASSERT_EQ(runApp("run " + kPendulum + common + "--shard " + std::to_string(i) + "/3 --out " +
                     d.back())
                  .status,
              0);
  }
  const std::string foreign = scratch("foreign").string();
  ASSERT_EQ(runApp("run " + kPendulum + common + "--seed 7 --shard 2/3 --out " + foreign).status,
            0);
  const std::string out = " --no-figures --out " + scratch("refused").string();
  const struct {
    std::string args, message;
  } cases[] = {
      {d[0] + " " + d[1], "shard 2/3 is missing"},
      {d[0] + " " + d[1] + " " + d[1] + " " + d[2], "shard 1/3 is given twice"},
      {d[0] + " " + d[1] + " " + foreign, "ran another scenario"},
      {d[0] + " " + d[1] + " " + d[2] + "/nope", "cannot read"},
      {kPendulum, "is not JSON"},
  };
  for (const auto& c : cases) {
    const auto r = runApp("merge " + c.args + out);
    EXPECT_EQ(r.status, 2) << c.args << ": " << r.out;
    EXPECT_NE(r.out.find(c.message), std::string::npos) << c.args << ": " << r.out;
    EXPECT_FALSE(fs::exists(scratch("refused") / "summary.json"));
  }
  // A JSON file that is not a partial result, and a corrupted one.
  const fs::path bad = scratch("bad.json");
  std::ofstream(bad) << "{\"format\": \"something else\"}";
  auto r = runApp("merge " + bad.string() + out);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("not a shard's partial result"), std::string::npos) << r.out;
  json p = json::parse(slurp(fs::path(d[1]) / "partial.json"));
  p["tube"]["runs"] = json::array();  // shard 1 of 2 runs in 3 holds run 0: now none
  std::ofstream(bad) << p.dump();
  r = runApp("merge " + d[0] + " " + bad.string() + " " + d[2] + out);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("holds 0 runs, not 1"), std::string::npos) << r.out;
  // What the merge of the three accepts.
  EXPECT_EQ(runApp("merge " + d[0] + " " + d[1] + " " + d[2] + out).status, 0);
}

TEST(ShardMerge, BadShardArgumentsExitWithStatus2) {
  for (const char* s : {"3/3", "1/0", "-1/2", "x", "1/2/3", "1", "a/b", "2/"}) {
    const auto r = runApp(std::string("run --runs 1 --no-figures -q --shard ") + s + " --out " +
                          scratch("badarg").string());
    EXPECT_EQ(r.status, 2) << s << ": " << r.out;
    EXPECT_NE(r.out.find("--shard must be I/N"), std::string::npos) << s << ": " << r.out;
  }
}

}  // namespace
