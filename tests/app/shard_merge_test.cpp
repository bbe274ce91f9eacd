// `tubempc run --shard I/N` and `tubempc merge` (docs/run.md, "Campaigns on many machines"):
// a campaign run in shards and merged gives the unsplit run's results (every figure that is
// not a wall-clock time equal, means to round-off, every CSV byte for byte), the merged timings
// are the percentiles of the sketches the shards stored (recomputed here from the files), a
// shard's file does not grow with its runs, and merge refuses what is not one campaign.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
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

// Equal JSON, but for means (sums folded shard by shard), equal to 1e-12 relative.
void expectSameSummary(const json& a, const json& b, const std::string& at = "") {
  if (a.is_object() && b.is_object()) {
    for (auto& [k, v] : a.items()) {
      ASSERT_TRUE(b.contains(k)) << at << "/" << k;
      if (k == "mean" && v.is_number())
        EXPECT_NEAR(v.get<double>(), b.at(k).get<double>(), 1e-12 * std::fabs(v.get<double>()))
            << at << "/" << k;
      else
        expectSameSummary(v, b.at(k), at + "/" + k);
    }
    EXPECT_EQ(a.size(), b.size()) << at;
  } else {
    EXPECT_EQ(a, b) << at;
  }
}

// The q-quantile of the sum of sketches as stored in partial.json (core/quantile_sketch.hpp:
// bucket i stands for 2 gamma^i / (gamma + 1), clamped to the exact extremes), for positive
// values, written apart from the sketch's own code.
double storedQuantile(const std::vector<json>& sketches, double q) {
  std::map<int, long long> buckets;
  long long n = 0;
  double lo = INFINITY, hi = -INFINITY, a = 0;
  for (const json& s : sketches) {
    a = s.at("relative_error").get<double>();
    n += s.at("counts")[0].get<long long>();
    EXPECT_EQ(s.at("counts")[2], 0);  // no zeros
    EXPECT_TRUE(s.at("negative")[1].empty());
    if (s.at("counts")[0] == 0) continue;
    lo = std::min(lo, s.at("min").get<double>());
    hi = std::max(hi, s.at("max").get<double>());
    const int first = s.at("positive")[0].get<int>();
    const auto& c = s.at("positive")[1];
    for (std::size_t k = 0; k < c.size(); ++k)
      buckets[first + static_cast<int>(k)] += c[k].get<long long>();
  }
  const long long rank = std::clamp<long long>(static_cast<long long>(std::ceil(q * n)), 1, n);
  if (rank == n) return hi;
  if (rank == 1) return lo;
  const double gamma = (1 + a) / (1 - a);
  long long seen = 0;
  for (const auto& [i, c] : buckets) {
    seen += c;
    if (rank <= seen) return std::clamp(2 * std::pow(gamma, i) / (gamma + 1), lo, hi);
  }
  return NAN;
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
  expectSameSummary(withoutTimings(a), withoutTimings(b));
  EXPECT_EQ(a.at("tube").at("tracking_cost_per_run"), b.at("tube").at("tracking_cost_per_run"));
  EXPECT_EQ(a.at("tube").at("tracking_cost_per_run").size(), 5u);
  for (const char* f : {"trajectories_ce.csv", "trajectories_tube.csv", "tubes.csv", "config.toml"})
    EXPECT_EQ(slurp(whole / f), slurp(merged / f)) << f;

  // The merged RTI and sample timings are the percentiles of the sketches the shards stored,
  // read back here from the partial files (the merge adds bucket counts: nothing re-measured).
  for (const char* c : {"ce", "tube"}) {
    std::vector<json> rti, sample;
    for (const fs::path& s : shards) {
      const json p = json::parse(slurp(s / "partial.json"));
      rti.push_back(p.at(c).at("digest").at("sketches").at("rti_us"));
      sample.push_back(p.at(c).at("digest").at("sketches").at("sample_us"));
    }
    long long rtis = 0;
    for (const json& s : rti) rtis += s.at("counts")[0].get<long long>();
    EXPECT_EQ(b.at(c).at("rtis").get<long long>(), rtis) << c;
    EXPECT_GT(rtis, 0) << c;
    for (const auto& [q, key] :
         {std::pair{0.5, "median"}, std::pair{0.99, "p99"}, std::pair{1.0, "max"}})
      EXPECT_DOUBLE_EQ(b.at(c).at("rti_us").at(key).get<double>(), storedQuantile(rti, q))
          << c << key;
    EXPECT_DOUBLE_EQ(b.at(c).at("sample_us").at("p99").get<double>(), storedQuantile(sample, 0.99))
        << c;
  }
}

// A collapsed campaign (the pendulum's high level stalls for good at 1 s, so every run's tubes
// expire): split in shards and merged, it reports the unsplit run's events and verdict, and
// both exit with status 1.
TEST(ShardMerge, MergedShardsReportTheUnsplitRunsFirstEvents) {
  const fs::path dir = scratch("stall"), whole = dir / "whole", merged = dir / "merged";
  fs::create_directories(dir);
  const fs::path cfg = dir / "stall.toml";
  std::ofstream(cfg) << "[model]\nname = \"pendulum\"\n[tube]\nterminal_set = \"none\"\n"
                        "[sim]\nduration = 2.5\ndisturbance = \"adversarial\"\n"
                        "freeze_from = 1.0\nfreeze_for = 100.0\n";
  const std::string common = " --runs 3 --controller tube --no-figures -q ";
  const auto w = runApp("run " + cfg.string() + common + "--jobs 2 --out " + whole.string());
  ASSERT_EQ(w.status, 1) << w.out;
  std::string parts;
  for (int i = 0; i < 2; ++i) {
    const fs::path p = dir / ("part" + std::to_string(i));
    const auto s = runApp("run " + cfg.string() + common + "--jobs 1 --shard " + std::to_string(i) +
                          "/2 --out " + p.string());
    ASSERT_EQ(s.status, 0) << s.out;  // a shard writes its part; the merge judges
    parts += " " + p.string();
  }
  const auto m = runApp("merge" + parts + " --no-figures --out " + merged.string());
  EXPECT_EQ(m.status, 1) << m.out;
  const json a = json::parse(slurp(whole / "summary.json")).at("tube");
  const json b = json::parse(slurp(merged / "summary.json")).at("tube");
  EXPECT_EQ(a.at("events"), b.at("events"));
  EXPECT_EQ(a.at("verdict"), b.at("verdict"));
  EXPECT_EQ(a.at("events").at("expiry").at("runs"), 3) << a.dump();
  EXPECT_EQ(b.at("verdict").at("status"), "collapsed");
}

// A shard's file holds digests and the recorded runs only: ten times the runs, far less than
// ten times the size.
TEST(ShardMerge, AShardsFileDoesNotGrowWithItsRuns) {
  std::uintmax_t bytes[2] = {0, 0};
  const int runs[2] = {3, 30};  // shard 1 of 2 (no nominal run) of 6 and of 60 runs
  for (int k = 0; k < 2; ++k) {
    const fs::path d = scratch("size" + std::to_string(k));
    const auto r =
        runApp("run " + kPendulum + " --runs " + std::to_string(2 * runs[k]) +
               " --controller tube --record-runs 2 --jobs 2 --shard 1/2 --no-figures -q --out " +
               d.string());
    ASSERT_EQ(r.status, 0) << r.out;
    bytes[k] = fs::file_size(d / "partial.json");
    const json p = json::parse(slurp(d / "partial.json"));
    EXPECT_EQ(p.at("tube").at("digest").at("runs"), runs[k]);
    EXPECT_EQ(p.at("tube").at("recorded").size(), 0u);  // runs 0 and 1 are shard 0's
  }
  // Kept records would make it 10x (about 11 kB per run); the sketches gain buckets as the
  // values spread, a few hundred bytes here.
  EXPECT_LT(static_cast<double>(bytes[1]), 2.0 * static_cast<double>(bytes[0]))
      << bytes[0] << " -> " << bytes[1] << " bytes";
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
  p["tube"]["digest"]["runs"] = 0;  // shard 1 of 2 runs in 3 holds run 0: now none
  std::ofstream(bad) << p.dump();
  r = runApp("merge " + d[0] + " " + bad.string() + " " + d[2] + out);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("holds 0 runs, not 1"), std::string::npos) << r.out;
  // A sketch whose bucket counts do not add up to its count.
  p = json::parse(slurp(fs::path(d[1]) / "partial.json"));
  p["tube"]["digest"]["sketches"]["rti_us"]["counts"][0] = 1;
  std::ofstream(bad) << p.dump();
  r = runApp("merge " + d[0] + " " + bad.string() + " " + d[2] + out);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.out.find("do not add up"), std::string::npos) << r.out;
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
