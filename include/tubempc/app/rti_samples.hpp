// The JSON of RTI timings in the shape of paper Table II, shared by `tubempc bench` (exact
// samples) and `tubempc run` (sketches), and the percentile JSON every command prints (median /
// p99 / max of the whole RTI and of the feedback phase; medians and p99 of integration,
// condensing, QP and the rest).
#pragma once
#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

#include "tubempc/core/stats.hpp"
#include "tubempc/sim/rti_timings.hpp"

namespace tubempc::app {

/// {"median", "p99", "max"} of timing samples, as every command reports them.
inline nlohmann::json percentileJson(const Percentiles& p) {
  return {{"median", p.median}, {"p99", p.p99}, {"max", p.max}};
}
inline nlohmann::json percentileJson(const std::vector<double>& v) {
  return percentileJson(percentiles(v));
}

/// The RTI block of paper Table II: the whole RTI and the feedback phase (median / p99 / max),
/// the phases' medians and p99, the counts.
template <class C>
nlohmann::json rtiTableJson(const RtiTimings<C>& t) {
  const Percentiles in = t.integrate.percentiles(), co = t.condense.percentiles(),
                    qp = t.qp.percentiles(), ot = t.other.percentiles();
  return {{"rti_us", percentileJson(t.total.percentiles())},
          {"feedback_us", percentileJson(t.feedback.percentiles())},
          {"phases_us",
           {{"integration", in.median},
            {"condensing", co.median},
            {"qp", qp.median},
            {"other", ot.median}}},
          {"phases_p99_us",
           {{"integration", in.p99}, {"condensing", co.p99}, {"qp", qp.p99}, {"other", ot.p99}}},
          {"rtis", t.total.count()},
          {"failed_rtis", t.failed}};
}

/// The RTIs by status, as `tubempc bench` and `tubempc run` count them.
template <class C>
nlohmann::json rtiStatusJson(const RtiTimings<C>& t) {
  nlohmann::json j = nlohmann::json::object();
  for (std::size_t s = 0; s < t.byStatus.size(); ++s)
    if (t.byStatus[s] > 0) j[to_string(static_cast<RtiStatus>(s))] = t.byStatus[s];
  return j;
}

}  // namespace tubempc::app
