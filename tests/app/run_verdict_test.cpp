// A collapse is never headlined as success (docs/run.md, "When a run collapses"): the verdict
// of a controller block, the events a digest keeps (earliest over the runs, the same however the
// runs are split), and the divergence check, each shown able to catch what it must.
#include "tubempc/app/run_verdict.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "tubempc/sim/run_digest.hpp"

namespace {

using nlohmann::json;
using tubempc::RunDigest;
using tubempc::RunResult;
using tubempc::app::runVerdict;

json event(int runs, int run = -1, double t = 0, const char* cause = nullptr) {
  json e{{"runs", runs}};
  if (run >= 0) e["first"] = {{"run", run}, {"t", t}};
  if (cause) e["first"]["cause"] = cause;
  return e;
}

// A tube block that held, with no events.
json heldBlock() {
  return {{"violating_runs", 0},
          {"tube_exits", 0},
          {"input_bound_violations", 0},
          {"fallbacks", 0},
          {"handover_rejects", 0},
          {"nominal", {{"violated", false}}},
          {"events",
           {{"rti_failure", event(0)},
            {"certification_failure", event(0)},
            {"expiry", event(0)},
            {"divergence", event(0)}}}};
}

}  // namespace

TEST(RunVerdict, AHeldRunSaysHeldAndNamesFailedRtisItSurvived) {
  json c = heldBlock();
  EXPECT_EQ(runVerdict(c, true, 4, "s").at("status"), "held");
  EXPECT_EQ(runVerdict(c, true, 4, "s").at("headline"), "held");
  EXPECT_TRUE(runVerdict(c, true, 4, "s").at("first_cause").is_null());
  c["events"]["rti_failure"] = event(2, 1, 0.1, "step rejected");
  const json v = runVerdict(c, true, 4, "s");
  EXPECT_EQ(v.at("status"), "held");
  EXPECT_NE(v.at("headline")
                .get<std::string>()
                .find("RTIs failed in 2 of 4 runs (first at t = 0.1 s, run 1: 'step rejected')"),
            std::string::npos)
      << v.dump();
}

TEST(RunVerdict, ACrossingOrAnExitIsAFailure) {
  for (const char* key : {"violating_runs", "tube_exits", "input_bound_violations"}) {
    json c = heldBlock();
    c[key] = 3;
    const json v = runVerdict(c, true, 10, "s");
    EXPECT_EQ(v.at("status"), "failed") << key;
    EXPECT_EQ(v.at("headline").get<std::string>().rfind("FAILED: ", 0), 0u) << v.dump();
  }
  json c = heldBlock();
  c["nominal"]["violated"] = true;
  EXPECT_EQ(runVerdict(c, true, 10, "s").at("status"), "failed");
}

TEST(RunVerdict, ExpiredTubesOrADivergedStateAreACollapseWithTheEarliestCause) {
  // The shape of the 4000-sample collapse of a user's model: every tube expired, the plant ran
  // away, and no exit was ever counted (the tubes had run out).
  json c = heldBlock();
  c["events"]["expiry"] = event(50, 3, 0.6);
  c["events"]["divergence"] = event(50, 0, 2.4);
  c["events"]["rti_failure"] = event(50, 2, 0.3, "integration failed");
  c["events"]["certification_failure"] = event(40, 0, 0.2, "integration failed");
  const json v = runVerdict(c, true, 50, "s");
  EXPECT_EQ(v.at("status"), "collapsed");
  const std::string h = v.at("headline");
  EXPECT_EQ(h.rfind("COLLAPSED: tubes expired in 50 of 50 runs (first at t = 0.6 s, run 3)", 0), 0u)
      << h;
  EXPECT_NE(h.find("the state diverged in 50 of 50 runs"), std::string::npos) << h;
  // The certification failed first (0.2 s before the RTI's 0.3 s): it is the first cause.
  EXPECT_EQ(v.at("first_cause").at("kind"), "certification");
  EXPECT_EQ(v.at("first_cause").at("run"), 0);
  EXPECT_NE(h.find("first cause: certification 'integration failed' at t = 0.2 s (run 0)"),
            std::string::npos)
      << h;
  // Exits and crossings do not hide it: a collapse is reported as one even with an exit.
  c["tube_exits"] = 5;
  EXPECT_EQ(runVerdict(c, true, 50, "s").at("status"), "collapsed");
  // Tubes that ran out with nothing failing: the high level published nothing in time.
  json stall = heldBlock();
  stall["events"]["expiry"] = event(2, 0, 2.0);
  stall["fallbacks"] = 40;
  const std::string hs = runVerdict(stall, true, 2, "s").at("headline");
  EXPECT_NE(hs.find("no RTI or certification failed: the high level published nothing in time "
                    "(40 fallbacks"),
            std::string::npos)
      << hs;
}

TEST(RunVerdict, TheCertaintyEquivalentControllerCollapsesOnlyWhenItDiverges) {
  json c = {{"violating_runs", 200},
            {"events", {{"rti_failure", event(0)}, {"divergence", event(0)}}}};
  // Crossing is its measure, not a collapse; but never headlined as "ok".
  const json v = runVerdict(c, false, 200, "s");
  EXPECT_EQ(v.at("status"), "crossed");
  EXPECT_EQ(v.at("headline"),
            "crossed a state constraint in 200 of 200 runs (no guarantee under "
            "disturbance)");
  EXPECT_EQ(runVerdict({{"violating_runs", 0}}, false, 200, "s").at("status"), "ok");
  c["events"]["divergence"] = event(7, 4, 1.5);
  EXPECT_EQ(runVerdict(c, false, 200, "s").at("status"), "collapsed");
}

TEST(RunDigestEvents, TheEarliestEventOverTheRunsIsKeptHoweverTheRunsAreSplit) {
  // Run r's RTI fails at t = (6 - r) / 10, run 5 never; run 1 and run 3 expire at the same time.
  std::vector<RunResult> runs(6);
  for (int r = 0; r < 5; ++r) runs[r].firstRtiFailure.note((6 - r) / 10.0, 3);
  runs[3].firstExpiry.note(1.0);
  runs[1].firstExpiry.note(1.0);
  runs[4].firstRtiFailure.note(0.0, 1);  // too late: the first note wins
  RunDigest whole, a, b;
  for (int r = 0; r < 6; ++r) whole.add(r, runs[r]);
  for (int r = 0; r < 3; ++r) a.add(r, runs[r]);
  for (int r = 3; r < 6; ++r) b.add(r, runs[r]);
  a.merge(b);
  for (const RunDigest* d : {&whole, &a}) {
    const auto& rti = d->events[0];
    EXPECT_EQ(rti.runs, 5);
    EXPECT_EQ(rti.firstRun, 4);
    EXPECT_DOUBLE_EQ(rti.first.t, 0.2);
    EXPECT_EQ(rti.first.code, 3);
    const auto& expiry = d->events[2];
    EXPECT_EQ(expiry.runs, 2);
    EXPECT_EQ(expiry.firstRun, 1);  // a tie goes to the lower run
    EXPECT_EQ(d->events[3].runs, 0);
    EXPECT_EQ(d->events[3].firstRun, -1);
  }
}

TEST(RunDigestEvents, TheDivergenceCheckCatchesARunawayOrANonFiniteState) {
  using tubempc::Vec;
  using tubempc::VecX;
  const VecX x0 = VecX::Constant(2, 0.0), xref = VecX::Constant(2, 1.0);
  EXPECT_FALSE(tubempc::detail::diverged<2>(Vec<2>(0.5, 3.0), x0, xref));
  EXPECT_FALSE(tubempc::detail::diverged<2>(Vec<2>(1500.0, 1.0), x0, xref));  // 1499 < 2000
  EXPECT_TRUE(tubempc::detail::diverged<2>(Vec<2>(1.0, 2e30), x0, xref));
  EXPECT_TRUE(tubempc::detail::diverged<2>(Vec<2>(NAN, 1.0), x0, xref));
  EXPECT_TRUE(tubempc::detail::diverged<2>(Vec<2>(1.0, -INFINITY), x0, xref));
}
