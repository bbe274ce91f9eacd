// The verdict of a campaign for one controller, from its block of the summary: what the one-line
// summary and the report say first (docs/run.md, "When a run collapses"). A run whose tubes
// expired or whose state diverged is a collapse, whatever else it counted; the first failed RTI
// or certification is named as its likely cause, with when and in which run it happened.
#pragma once
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

namespace tubempc::app {

/// {"status", "headline", "first_cause"} for the controller block `c` of a summary (the
/// "events", "violating_runs", ... that runSummary writes). status: tube: "held", "failed"
/// (a constraint crossed, a tube exit or an input-bound violation) or "collapsed" (tubes expired
/// or the state diverged); certainty-equivalent: "ok" or "collapsed" (diverged; crossing a
/// constraint is what it is compared on, not a collapse). first_cause is null when no RTI and
/// no certification failed. `timeUnit` labels the times.
nlohmann::json runVerdict(const nlohmann::json& c, bool tube, std::int64_t runs,
                          const std::string& timeUnit);

}  // namespace tubempc::app
