// A mergeable quantile sketch with a stated relative error, for campaigns whose memory must not
// grow with the number of runs (docs/run.md, "Campaigns in bounded memory").
//
// A value x != 0 is counted in the logarithmic bucket i = ceil(log_gamma |x|), the interval
// (gamma^(i-1), gamma^i], with gamma = (1 + a) / (1 - a); the bucket stands for the value
// 2 gamma^i / (gamma + 1), which is within relative error a of every value in the bucket. The
// nearest-rank quantile (core/stats.hpp) is the value of the bucket that holds that rank, so it
// is within relative error a of the exact nearest-rank quantile, whatever the distribution.
// Count, minimum and maximum are exact; the sum is compensated (Neumaier), so a merge differs
// from the sum in one pass only by the last bits. Negative values have a store of their own, and
// zeros, magnitudes below minMagnitude (counted as zeros), infinities and NaNs are counted apart
// (NaNs are in count() but in no quantile).
// Merging adds bucket counts: the merge of the sketches of shards is, bucket for bucket, the
// sketch of the whole campaign in any order. Memory is one counter per bucket between the
// smallest and the largest magnitude seen: log(max / min) / log(gamma) buckets (about 1,400 for
// values spanning six decades at a = 0.005), whatever the count. Not for real-time use (it
// allocates as the range grows).
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include "tubempc/core/stats.hpp"

namespace tubempc {

class QuantileSketch {
 public:
  /// Magnitudes below this count as zero (bounds the bucket range from below).
  static constexpr double minMagnitude = 1e-200;

  /// Relative error a of every quantile, in (0, 0.5).
  explicit QuantileSketch(double relativeError = 0.005) : a_(relativeError) {
    if (!(relativeError > 0 && relativeError < 0.5))
      throw std::invalid_argument("QuantileSketch: the relative error must be in (0, 0.5)");
    gamma_ = (1 + a_) / (1 - a_);
    logGamma_ = std::log(gamma_);
  }

  double relativeError() const { return a_; }

  void add(double x) {
    ++count_;
    if (std::isnan(x)) {
      ++nan_;
      return;
    }
    min_ = std::min(min_, x);
    max_ = std::max(max_, x);
    if (std::isinf(x)) {
      ++(x > 0 ? posInf_ : negInf_);
      return;
    }
    addToSum(x, 0.0);
    if (std::fabs(x) < minMagnitude) {
      ++zero_;
      return;
    }
    (x > 0 ? pos_ : neg_).add(index(std::fabs(x)), 1);
  }

  /// Adds the other sketch's counts; throws std::invalid_argument when its relative error
  /// differs (the buckets would not line up).
  void merge(const QuantileSketch& o) {
    if (o.a_ != a_)
      throw std::invalid_argument("QuantileSketch: merging sketches of different accuracy");
    count_ += o.count_;
    nan_ += o.nan_;
    zero_ += o.zero_;
    posInf_ += o.posInf_;
    negInf_ += o.negInf_;
    min_ = std::min(min_, o.min_);
    max_ = std::max(max_, o.max_);
    addToSum(o.sum_, o.comp_);
    pos_.merge(o.pos_);
    neg_.merge(o.neg_);
  }

  std::int64_t count() const { return count_; }
  std::int64_t nanCount() const { return nan_; }
  /// Exact extremes of the non-NaN values (+inf / -inf while there are none).
  double min() const { return min_; }
  double max() const { return max_; }
  /// Sum of the finite values.
  double sum() const { return sum_ + comp_; }
  /// Mean of the finite values (0 without any).
  double mean() const {
    const std::int64_t n = count_ - nan_ - posInf_ - negInf_;
    return n > 0 ? sum() / static_cast<double>(n) : 0.0;
  }

  /// The nearest-rank q-quantile of the non-NaN values, within the relative error of the exact
  /// one (exact for the extremes and for ranks that fall on zeros or infinities); 0 when empty.
  double quantile(double q) const {
    const std::int64_t n = count_ - nan_;
    if (n <= 0) return 0.0;
    auto rank = static_cast<std::int64_t>(std::ceil(q * static_cast<double>(n)));
    rank = std::clamp<std::int64_t>(rank, 1, n);
    if (rank == n) return max_;
    if (rank == 1) return min_;
    // Walk in increasing order: -inf, negatives by decreasing magnitude, zeros, positives.
    std::int64_t seen = negInf_;
    if (rank <= seen) return -INFINITY;
    for (int k = static_cast<int>(neg_.counts.size()) - 1; k >= 0; --k) {
      seen += neg_.counts[static_cast<std::size_t>(k)];
      if (rank <= seen) return clampToRange(-value(neg_.first + k));
    }
    seen += zero_;
    if (rank <= seen) return 0.0;
    for (std::size_t k = 0; k < pos_.counts.size(); ++k) {
      seen += pos_.counts[k];
      if (rank <= seen) return clampToRange(value(pos_.first + static_cast<int>(k)));
    }
    return INFINITY;  // the rank is among the +inf values
  }

  /// Median, p99, max, mean and count as core/stats.hpp's percentiles() reports them (count
  /// saturates at INT_MAX).
  Percentiles percentiles() const {
    Percentiles p;
    const std::int64_t n = count_ - nan_;
    p.count = static_cast<int>(std::min<std::int64_t>(n, std::numeric_limits<int>::max()));
    if (n <= 0) return p;
    p.median = quantile(0.5);
    p.p99 = quantile(0.99);
    p.max = max_;
    p.mean = mean();
    return p;
  }

  /// The buckets in use (for files and tests): the store of the positive or negative values,
  /// its first bucket index and the counts from there on.
  struct Store {
    int first = 0;
    std::vector<std::int64_t> counts;

    void add(int i, std::int64_t c) {
      if (counts.empty()) {
        first = i;
        counts.assign(1, 0);
      } else if (i < first) {
        counts.insert(counts.begin(), static_cast<std::size_t>(first - i), 0);
        first = i;
      } else if (i >= first + static_cast<int>(counts.size())) {
        counts.resize(static_cast<std::size_t>(i - first) + 1, 0);
      }
      counts[static_cast<std::size_t>(i - first)] += c;
    }
    void merge(const Store& o) {
      for (std::size_t k = 0; k < o.counts.size(); ++k)
        if (o.counts[k] != 0) add(o.first + static_cast<int>(k), o.counts[k]);
    }
  };
  const Store& positives() const { return pos_; }
  const Store& negatives() const { return neg_; }
  /// Bucket memory in use, in counters.
  std::size_t buckets() const { return pos_.counts.size() + neg_.counts.size(); }

  /// The sketch's whole state, for writing it out and reading it back exactly.
  struct State {
    double relativeError = 0.005;
    std::int64_t count = 0, nan = 0, zero = 0, posInf = 0, negInf = 0;
    double min = INFINITY, max = -INFINITY, sum = 0, comp = 0;
    Store pos, neg;
  };
  State state() const {
    return {a_, count_, nan_, zero_, posInf_, negInf_, min_, max_, sum_, comp_, pos_, neg_};
  }
  /// Throws std::invalid_argument when the state is inconsistent (counts that do not add up).
  static QuantileSketch fromState(const State& s) {
    QuantileSketch q(s.relativeError);
    std::int64_t buckets = 0;
    for (const Store* st : {&s.pos, &s.neg})
      for (std::int64_t c : st->counts) {
        if (c < 0) throw std::invalid_argument("QuantileSketch: a negative bucket count");
        buckets += c;
      }
    if (s.nan < 0 || s.zero < 0 || s.posInf < 0 || s.negInf < 0 ||
        s.count != buckets + s.nan + s.zero + s.posInf + s.negInf)
      throw std::invalid_argument("QuantileSketch: the counts do not add up to the total");
    q.count_ = s.count;
    q.nan_ = s.nan;
    q.zero_ = s.zero;
    q.posInf_ = s.posInf;
    q.negInf_ = s.negInf;
    q.min_ = s.min;
    q.max_ = s.max;
    q.sum_ = s.sum;
    q.comp_ = s.comp;
    q.pos_ = s.pos;
    q.neg_ = s.neg;
    return q;
  }

 private:
  int index(double m) const { return static_cast<int>(std::ceil(std::log(m) / logGamma_)); }
  double value(int i) const { return 2.0 * std::pow(gamma_, i) / (gamma_ + 1.0); }
  // A bucket's value may lie outside the exact extremes; the extremes are closer.
  double clampToRange(double v) const { return std::clamp(v, min_, max_); }
  // Neumaier's compensated sum: the running sum plus the rounding errors it dropped.
  void addToSum(double x, double xComp) {
    const double t = sum_ + x;
    comp_ += std::fabs(sum_) >= std::fabs(x) ? (sum_ - t) + x : (x - t) + sum_;
    comp_ += xComp;
    sum_ = t;
  }

  double a_, gamma_ = 0, logGamma_ = 0;
  std::int64_t count_ = 0, nan_ = 0, zero_ = 0, posInf_ = 0, negInf_ = 0;
  double min_ = INFINITY, max_ = -INFINITY, sum_ = 0, comp_ = 0;
  Store pos_, neg_;
};

}  // namespace tubempc
