// An RTI's timings in the columns of paper Table II (the whole RTI = preparation + feedback, the
// feedback phase, integration, condensing, QP, and the rest) and the RTIs by status, collected
// by C: ExactSamples keeps every value for exact percentiles (`tubempc bench`), QuantileSketch
// keeps memory independent of the count (campaigns, sim/run_digest.hpp).
#pragma once
#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include "tubempc/core/stats.hpp"
#include "tubempc/rti/rti_options.hpp"

namespace tubempc {

/// Every value, for exact nearest-rank percentiles (core/stats.hpp).
struct ExactSamples {
  std::vector<double> values;
  void add(double x) { values.push_back(x); }
  std::int64_t count() const { return static_cast<std::int64_t>(values.size()); }
  Percentiles percentiles() const { return tubempc::percentiles(values); }
};

template <class C>
struct RtiTimings {
  C total, feedback, integrate, condense, qp, other;  ///< [us]
  std::int64_t failed = 0;                            ///< RTIs whose status is not Ok
  std::array<std::int64_t, 7> byStatus{};             ///< by RtiStatus

  /// The columns by their names in the shard files and the summary.
  static constexpr std::pair<const char*, C RtiTimings::*> kColumns[] = {
      {"rti_us", &RtiTimings::total},
      {"feedback_us", &RtiTimings::feedback},
      {"integrate_us", &RtiTimings::integrate},
      {"condense_us", &RtiTimings::condense},
      {"qp_us", &RtiTimings::qp},
      {"other_us", &RtiTimings::other}};

  void add(const RtiInfo& i) {
    const double t = i.tPrepare + i.tFeedback;
    total.add(t);
    feedback.add(i.tFeedback);
    integrate.add(i.tIntegrate);
    condense.add(i.tCondense);
    qp.add(i.tQp);
    other.add(t - i.tIntegrate - i.tCondense - i.tQp);
    failed += i.status != RtiStatus::Ok ? 1 : 0;
    const auto s = static_cast<std::size_t>(i.status);
    if (s < byStatus.size()) ++byStatus[s];
  }
  /// Folds another's in (C with merge(): the sketches).
  void merge(const RtiTimings& o) {
    for (const auto& [name, f] : kColumns) (this->*f).merge(o.*f);
    failed += o.failed;
    for (std::size_t s = 0; s < byStatus.size(); ++s) byStatus[s] += o.byStatus[s];
  }
};

}  // namespace tubempc
