// Per-RTI timing samples and their summary in the shape of paper Table II, shared by
// `tubempc bench` and `tubempc run` (and the percentile JSON every command prints) (median / p99 /
// max of the whole RTI and of the feedback phase; medians and p99 of integration, condensing, QP
// and the rest).
#pragma once
#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

#include "tubempc/core/stats.hpp"
#include "tubempc/rti/rti_options.hpp"

namespace tubempc::app {

/// {"median", "p99", "max"} of timing samples, as every command reports them.
inline nlohmann::json percentileJson(const Percentiles& p) {
  return {{"median", p.median}, {"p99", p.p99}, {"max", p.max}};
}
inline nlohmann::json percentileJson(const std::vector<double>& v) {
  return percentileJson(percentiles(v));
}

/// The RTI block of paper Table II from each column's percentiles: the whole RTI and the
/// feedback phase (median / p99 / max), the phases' medians and p99.
inline nlohmann::json rtiTableJson(const Percentiles& rti, const Percentiles& feedback,
                                   const Percentiles& integrate, const Percentiles& condense,
                                   const Percentiles& qp, const Percentiles& other,
                                   std::int64_t rtis, std::int64_t failures) {
  return {{"rti_us", percentileJson(rti)},
          {"feedback_us", percentileJson(feedback)},
          {"phases_us",
           {{"integration", integrate.median},
            {"condensing", condense.median},
            {"qp", qp.median},
            {"other", other.median}}},
          {"phases_p99_us",
           {{"integration", integrate.p99},
            {"condensing", condense.p99},
            {"qp", qp.p99},
            {"other", other.p99}}},
          {"rtis", rtis},
          {"failed_rtis", failures}};
}

struct RtiSamples {
  std::vector<double> rti, feedback, integrate, condense, qp, other;
  int failures = 0;
  void add(const RtiInfo& i) {
    const double total = i.tPrepare + i.tFeedback;
    rti.push_back(total);
    feedback.push_back(i.tFeedback);
    integrate.push_back(i.tIntegrate);
    condense.push_back(i.tCondense);
    qp.push_back(i.tQp);
    other.push_back(total - i.tIntegrate - i.tCondense - i.tQp);
    if (i.status != RtiStatus::Ok) ++failures;
  }
  nlohmann::json json() const {
    return rtiTableJson(percentiles(rti), percentiles(feedback), percentiles(integrate),
                        percentiles(condense), percentiles(qp), percentiles(other),
                        static_cast<std::int64_t>(rti.size()), failures);
  }
};

}  // namespace tubempc::app
