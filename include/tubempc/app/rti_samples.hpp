// Per-RTI timing samples and their summary in the shape of paper Table II, shared by
// `tubempc bench` and `tubempc run` (and the percentile JSON every command prints) (median / p99 /
// max of the whole RTI and of the feedback phase; medians and p99 of integration, condensing, QP
// and the rest).
#pragma once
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
    auto med = [](const std::vector<double>& v) { return percentiles(v).median; };
    auto p99 = [](const std::vector<double>& v) { return percentiles(v).p99; };
    return {{"rti_us", percentileJson(rti)},
            {"feedback_us", percentileJson(feedback)},
            {"phases_us",
             {{"integration", med(integrate)},
              {"condensing", med(condense)},
              {"qp", med(qp)},
              {"other", med(other)}}},
            {"phases_p99_us",
             {{"integration", p99(integrate)},
              {"condensing", p99(condense)},
              {"qp", p99(qp)},
              {"other", p99(other)}}},
            {"rtis", rti.size()},
            {"failed_rtis", failures}};
  }
};

}  // namespace tubempc::app
