// The quantile sketch (core/quantile_sketch.hpp) against the exact nearest-rank percentiles of
// core/stats.hpp: within its relative error on every distribution a campaign produces, merged
// shards equal to the sketch of the whole, memory independent of the count, and a state that
// reads back exactly.
#include "tubempc/core/quantile_sketch.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

using namespace tubempc;

namespace {

// The exact nearest-rank q-quantile.
double exactQuantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const auto n = static_cast<double>(v.size());
  auto i = static_cast<std::size_t>(std::ceil(q * n));
  i = std::clamp<std::size_t>(i, 1, v.size());
  return v[i - 1];
}

// Timings (log-normal), errors (uniform near zero), signed values with zeros: the kinds of
// figures a campaign summarises.
std::vector<double> sample(int kind, int n, std::mt19937& rng) {
  std::vector<double> v(static_cast<std::size_t>(n));
  std::lognormal_distribution<double> logn(3.0, 1.5);
  std::uniform_real_distribution<double> uni(0.0, 1e-3);
  std::normal_distribution<double> gauss(0.0, 2.0);
  for (double& x : v) {
    if (kind == 0)
      x = logn(rng);
    else if (kind == 1)
      x = uni(rng);
    else
      x = rng() % 7 == 0 ? 0.0 : gauss(rng);
  }
  return v;
}

const double kQs[] = {0.001, 0.01, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99, 0.999, 1.0};

TEST(QuantileSketch, EveryQuantileIsWithinTheRelativeErrorOfTheExactOne) {
  std::mt19937 rng(7);
  for (double a : {0.01, 0.005, 0.001})
    for (int kind = 0; kind < 3; ++kind) {
      const std::vector<double> v = sample(kind, 20000, rng);
      QuantileSketch s(a);
      for (double x : v) s.add(x);
      for (double q : kQs) {
        const double exact = exactQuantile(v, q), est = s.quantile(q);
        EXPECT_LE(std::fabs(est - exact), a * std::fabs(exact) * (1 + 1e-12))
            << "a " << a << " kind " << kind << " q " << q;
      }
      const Percentiles p = s.percentiles(), e = percentiles(v);
      EXPECT_EQ(p.count, e.count);
      EXPECT_EQ(p.max, e.max);
      EXPECT_NEAR(p.mean, e.mean, 1e-12 * std::fabs(e.mean) + 1e-15);
      EXPECT_EQ(s.min(), *std::min_element(v.begin(), v.end()));
    }
}

// The bound is tight enough to mean something: a sketch ten times coarser misses it.
TEST(QuantileSketch, ACoarserSketchBreaksTheFinerBound) {
  std::mt19937 rng(3);
  const std::vector<double> v = sample(0, 20000, rng);
  QuantileSketch coarse(0.05);
  for (double x : v) coarse.add(x);
  double worst = 0;
  for (double q : kQs) {
    const double exact = exactQuantile(v, q);
    worst = std::max(worst, std::fabs(coarse.quantile(q) - exact) / exact);
  }
  EXPECT_GT(worst, 0.005);
  EXPECT_LE(worst, 0.05 * (1 + 1e-12));
}

TEST(QuantileSketch, MergedShardsEqualTheSketchOfTheWhole) {
  std::mt19937 rng(11);
  std::vector<double> v = sample(2, 9000, rng);
  v.push_back(INFINITY);
  v.push_back(-INFINITY);
  v.push_back(NAN);
  QuantileSketch whole;
  for (double x : v) whole.add(x);
  QuantileSketch merged;
  for (int shard = 0; shard < 4; ++shard) {
    QuantileSketch part;
    for (std::size_t i = static_cast<std::size_t>(shard); i < v.size(); i += 4) part.add(v[i]);
    merged.merge(part);
  }
  const auto a = whole.state(), b = merged.state();
  EXPECT_EQ(a.count, b.count);
  EXPECT_EQ(a.nan, b.nan);
  EXPECT_EQ(a.zero, b.zero);
  EXPECT_EQ(a.posInf, 1);
  EXPECT_EQ(a.negInf, 1);
  EXPECT_EQ(a.pos.first, b.pos.first);
  EXPECT_EQ(a.pos.counts, b.pos.counts);
  EXPECT_EQ(a.neg.counts, b.neg.counts);
  for (double q : kQs) EXPECT_EQ(whole.quantile(q), merged.quantile(q)) << q;
  EXPECT_NEAR(whole.sum(), merged.sum(), 1e-13 * std::fabs(whole.sum()));
  EXPECT_EQ(whole.quantile(0.0), -INFINITY);
  EXPECT_EQ(whole.quantile(1.0), INFINITY);
  EXPECT_EQ(whole.count(), 9003);
  EXPECT_EQ(whole.percentiles().count, 9002);  // the NaN is in no quantile
}

TEST(QuantileSketch, MemoryDoesNotGrowWithTheCount) {
  std::mt19937 rng(5);
  std::lognormal_distribution<double> logn(3.0, 1.0);
  QuantileSketch s;
  std::size_t at1e3 = 0;
  for (int i = 1; i <= 1000000; ++i) {
    s.add(std::clamp(logn(rng), 1.0, 1e5));  // timings between 1 us and 100 ms
    if (i == 1000) at1e3 = s.buckets();
  }
  // Five decades at a = 0.005: log(1e5) / log(1.01005) = 1,152 buckets at most.
  EXPECT_LE(s.buckets(), 1153u);
  EXPECT_LT(s.buckets(), 2 * at1e3);
}

TEST(QuantileSketch, StateReadsBackExactlyAndBadStatesAreRefused) {
  std::mt19937 rng(9);
  QuantileSketch s;
  for (double x : sample(2, 500, rng)) s.add(x);
  const QuantileSketch r = QuantileSketch::fromState(s.state());
  for (double q : kQs) EXPECT_EQ(r.quantile(q), s.quantile(q));
  EXPECT_EQ(r.sum(), s.sum());
  auto bad = s.state();
  bad.count += 1;
  EXPECT_THROW(QuantileSketch::fromState(bad), std::invalid_argument);
  bad = s.state();
  bad.pos.counts.at(0) = -1;
  EXPECT_THROW(QuantileSketch::fromState(bad), std::invalid_argument);
  EXPECT_THROW(QuantileSketch(0.0), std::invalid_argument);
  EXPECT_THROW(QuantileSketch(0.5), std::invalid_argument);
  QuantileSketch other(0.01);
  EXPECT_THROW(s.merge(other), std::invalid_argument);
}

TEST(QuantileSketch, EmptyAndSingleValueSketches) {
  QuantileSketch s;
  EXPECT_EQ(s.quantile(0.5), 0.0);
  EXPECT_EQ(s.percentiles().count, 0);
  EXPECT_EQ(s.mean(), 0.0);
  s.add(42.5);
  for (double q : kQs) EXPECT_EQ(s.quantile(q), 42.5);
  s.add(0.0);
  EXPECT_EQ(s.quantile(0.5), 0.0);
  EXPECT_EQ(s.quantile(1.0), 42.5);
}

}  // namespace
