// The campaign digest (sim/run_digest.hpp): on a real pendulum campaign its counts equal the
// runs' sums and its percentiles are within the sketch's relative error of the exact ones; split
// and merged it has the whole campaign's counts and buckets; it does not depend on the number of
// workers; its memory does not grow with the runs; and each of its checks can fail.
#include "tubempc/sim/run_digest.hpp"

#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "tubempc/compose/dispatch.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/core/stats.hpp"
#include "tubempc/sim/scenario_run.hpp"

namespace tubempc {
namespace {

const std::string kPendulum = std::string(TUBEMPC_SOURCE_DIR) + "/models/pendulum/scenario.toml";

// Relative distance of an estimate from the exact value.
double relErr(double est, double exact) {
  return exact == 0 ? std::fabs(est) : std::fabs(est - exact) / std::fabs(exact);
}

void expectSketchWithin(const QuantileSketch& s, const std::vector<double>& exact,
                        const char* what) {
  const Percentiles e = percentiles(exact), g = s.percentiles();
  ASSERT_EQ(g.count, e.count) << what;
  EXPECT_LE(relErr(g.median, e.median), s.relativeError() * (1 + 1e-12)) << what;
  EXPECT_LE(relErr(g.p99, e.p99), s.relativeError() * (1 + 1e-12)) << what;
  EXPECT_EQ(g.max, e.max) << what;
  EXPECT_NEAR(g.mean, e.mean, 1e-12 * std::fabs(e.mean)) << what;
}

// Every counter and every bucket equal (of the timings only the counts unless `sameTimings`:
// two campaigns measure different times); sums to round-off.
void expectSameDigest(const RunDigest& a, const RunDigest& b, bool sameTimings = true) {
  EXPECT_EQ(a.runs, b.runs);
  EXPECT_EQ(a.violatingRuns, b.violatingRuns);
  EXPECT_EQ(a.counters, b.counters);
  EXPECT_EQ(a.handoverByMethod, b.handoverByMethod);
  EXPECT_EQ(a.certifyFailureByCause, b.certifyFailureByCause);
  EXPECT_EQ(a.maxViolation, b.maxViolation);
  EXPECT_EQ(a.maxTubeRatio, b.maxTubeRatio);
  EXPECT_EQ(a.constraintMax, b.constraintMax);
  EXPECT_EQ(a.rti.failed, b.rti.failed);
  EXPECT_EQ(a.rti.byStatus, b.rti.byStatus);
  std::vector<std::pair<std::string, std::pair<const QuantileSketch*, const QuantileSketch*>>> all;
  for (const auto& [name, f] : RunDigest::kSketches) all.push_back({name, {&(a.*f), &(b.*f)}});
  for (const auto& [name, f] : RtiTimings<QuantileSketch>::kColumns)
    all.push_back({name, {&(a.rti.*f), &(b.rti.*f)}});
  for (const auto& [name, xy] : all) {
    const QuantileSketch &x = *xy.first, &y = *xy.second;
    EXPECT_EQ(x.count(), y.count()) << name;
    if (!sameTimings && name.ends_with("_us")) continue;  // wall-clock times
    EXPECT_EQ(x.min(), y.min()) << name;
    EXPECT_EQ(x.max(), y.max()) << name;
    EXPECT_EQ(x.positives().first, y.positives().first) << name;
    EXPECT_EQ(x.positives().counts, y.positives().counts) << name;
    EXPECT_EQ(x.negatives().counts, y.negatives().counts) << name;
    EXPECT_NEAR(x.sum(), y.sum(), 1e-12 * std::fabs(x.sum()) + 1e-300) << name;
  }
  for (const auto& [name, f] : RunDigest::kWorst) {
    EXPECT_EQ((a.*f).run, (b.*f).run) << name;
    EXPECT_EQ((a.*f).value, (b.*f).value) << name;
  }
}

// The number of failures the checks in f() report (intercepted: they do not fail this test).
template <class F>
int failuresOf(F f) {
  ::testing::TestPartResultArray results;
  {
    ::testing::ScopedFakeTestPartResultReporter reporter(
        ::testing::ScopedFakeTestPartResultReporter::INTERCEPT_ONLY_CURRENT_THREAD, &results);
    f();
  }
  return results.size();
}

class PendulumCampaign : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    cfg_ = loadScenario(kPendulum);
    cfg_.sim.runs = 12;
    ScenarioRunOptions opt;
    opt.jobs = 2;
    opt.recordRuns = cfg_.sim.runs;  // every run in full, for the exact figures
    whole_ = runScenario(cfg_, opt);
  }
  static ScenarioConfig cfg_;
  static ScenarioResult whole_;
};
ScenarioConfig PendulumCampaign::cfg_;
ScenarioResult PendulumCampaign::whole_;

TEST_F(PendulumCampaign, CountsAreTheRunsSumsAndPercentilesWithinTheSketchError) {
  for (const ControllerResult* c : {&whole_.ce, &whole_.tube}) {
    const RunDigest& d = c->digest;
    ASSERT_EQ(c->recorded.size(), 12u);
    ASSERT_EQ(d.runs, 12);
    std::vector<double> finalError, cost, sample, rti, qp;
    std::int64_t violating = 0;
    std::vector<std::int64_t> sums(kRunCounterCount, 0);
    RunDigest::Worst worst;
    for (int r = 0; r < 12; ++r) {
      const RunResult& x = c->recorded[static_cast<std::size_t>(r)];
      finalError.push_back(x.finalError);
      cost.push_back(x.trackingCost);
      sample.insert(sample.end(), x.sampleUs.begin(), x.sampleUs.end());
      for (const RtiInfo& i : x.rti) {
        rti.push_back(i.tPrepare + i.tFeedback);
        qp.push_back(i.tQp);
      }
      violating += x.violated() ? 1 : 0;
      for (std::size_t k = 0; k < kRunCounterCount; ++k) sums[k] += x.*kRunCounters[k].second;
      if (x.trackingCost > worst.value) worst = {r, x.trackingCost};
    }
    EXPECT_EQ(d.violatingRuns, violating);
    for (std::size_t k = 0; k < kRunCounterCount; ++k)
      EXPECT_EQ(d.counters[k], sums[k]) << kRunCounters[k].first;
    EXPECT_GT(d.total(&RunResult::samples), 0);
    EXPECT_EQ(d.worstTrackingCost.run, worst.run);
    EXPECT_EQ(d.worstTrackingCost.value, worst.value);
    expectSketchWithin(d.finalError, finalError, "final error");
    expectSketchWithin(d.trackingCost, cost, "tracking cost");
    expectSketchWithin(d.sampleUs, sample, "sample time");
    expectSketchWithin(d.rti.total, rti, "RTI time");
    expectSketchWithin(d.rti.qp, qp, "QP time");
  }
}

TEST_F(PendulumCampaign, ShardsMergedAndOneWorkerGiveTheWholeDigest) {
  // 12 runs in 3 shards, each on one worker, merged in shard order.
  ControllerResult ce, tube;
  for (int s = 0; s < 3; ++s) {
    ScenarioRunOptions opt;
    opt.jobs = 1;
    opt.recordRuns = 2;
    opt.shard = s;
    opt.shards = 3;
    const ScenarioResult part = runScenario(cfg_, opt);
    EXPECT_EQ(part.tube.digest.runs, 4);
    EXPECT_EQ(part.tube.recorded.size(), 2u);
    ce.digest.merge(part.ce.digest);
    tube.digest.merge(part.tube.digest);
  }
  expectSameDigest(tube.digest, whole_.tube.digest, false);
  expectSameDigest(ce.digest, whole_.ce.digest, false);
}

// Synthetic runs: the checks above can fail, and memory stays put as the runs grow.
RunResult syntheticRun(std::mt19937& rng) {
  std::lognormal_distribution<double> t(4.0, 0.7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  RunResult r;
  r.maxExcess = u(rng) - 0.9;
  r.constraintMax = {r.maxExcess, -u(rng)};
  r.finalError = u(rng) * 1e-2;
  r.trackingCost = 10 + u(rng);
  r.samples = 30;
  r.fallbacks = u(rng) < 0.1 ? 1 : 0;
  for (int k = 0; k < 30; ++k) r.sampleUs.push_back(t(rng));
  for (int k = 0; k < 60; ++k) {
    RtiInfo i;
    i.status = RtiStatus::Ok;
    i.tPrepare = t(rng);
    i.tFeedback = 0.1 * t(rng);
    r.rti.push_back(i);
  }
  return r;
}

std::size_t buckets(const RunDigest& d) {
  std::size_t n = 0;
  for (const auto& [name, f] : RunDigest::kSketches) n += (d.*f).buckets();
  for (const auto& [name, f] : RtiTimings<QuantileSketch>::kColumns) n += (d.rti.*f).buckets();
  return n;
}

TEST(RunDigest, MemoryDoesNotGrowWithTheRuns) {
  std::mt19937 rng(3);
  RunDigest d;
  std::size_t at1000 = 0;
  for (int r = 0; r < 10000; ++r) {
    d.add(r, syntheticRun(rng));
    if (r == 999) at1000 = buckets(d);
  }
  const std::size_t at10000 = buckets(d);
  EXPECT_EQ(d.runs, 10000);
  EXPECT_EQ(d.total(&RunResult::samples), 10000 * 30);
  // Buckets grow only with the range the values span (a few more extremes over 10x the runs).
  EXPECT_LT(at10000, at1000 + at1000 / 4);
  EXPECT_LT(at10000, 10000u);
}

TEST(RunDigest, TheChecksCatchADifferentDigest) {
  std::mt19937 rng(5);
  std::vector<RunResult> runs;
  for (int r = 0; r < 200; ++r) runs.push_back(syntheticRun(rng));
  RunDigest a, b;
  for (int r = 0; r < 200; ++r) a.add(r, runs[static_cast<std::size_t>(r)]);
  runs[17].fallbacks += 1;  // one more fallback
  for (int r = 0; r < 200; ++r) b.add(r, runs[static_cast<std::size_t>(r)]);
  EXPECT_GT(failuresOf([&] { expectSameDigest(a, b); }), 0);
  expectSameDigest(a, a);
  // Percentiles 3 % off the exact ones are caught.
  std::vector<double> cost;
  QuantileSketch off;
  for (const RunResult& r : runs) {
    cost.push_back(r.trackingCost);
    off.add(1.03 * r.trackingCost);
  }
  expectSketchWithin(b.trackingCost, cost, "the right one");
  EXPECT_GT(failuresOf([&] { expectSketchWithin(off, cost, "shifted"); }), 0);
  // The worst run: the largest value, the first run on a tie.
  RunDigest::Worst w;
  w.offer(5, 1.0);
  w.offer(3, 1.0);
  w.offer(9, 0.5);
  EXPECT_EQ(w.run, 3);
  EXPECT_EQ(w.value, 1.0);
}

}  // namespace
}  // namespace tubempc
