// Order statistics of timing samples (median, p99, max), as benchmarks report them.
#pragma once
#include <algorithm>
#include <cmath>
#include <vector>

namespace tubempc {

struct Percentiles {
  double median = 0, p99 = 0, max = 0, mean = 0;
  int count = 0;
};

/// Nearest-rank percentiles of the samples (copied and sorted; not for real-time use).
inline Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  p.count = static_cast<int>(v.size());
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  auto rank = [&](double q) {
    const auto i = static_cast<std::size_t>(std::ceil(q * v.size())) - 1;
    return v[std::min(i, v.size() - 1)];
  };
  p.median = rank(0.5);
  p.p99 = rank(0.99);
  p.max = v.back();
  double s = 0;
  for (double x : v) s += x;
  p.mean = s / v.size();
  return p;
}

}  // namespace tubempc
