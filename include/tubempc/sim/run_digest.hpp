// What a campaign keeps of one controller's disturbed runs, in memory independent of their
// number (docs/run.md, "Campaigns in bounded memory"): the counters' exact sums, the exact
// extremes, quantile sketches (core/quantile_sketch.hpp) for every percentile, and the worst
// run by each figure. Runs are folded in run order, shards in shard order, so that a campaign's
// digest does not depend on how many threads ran it; a merge of shards has the unsplit run's
// counts, extremes and sketch buckets exactly, and its sums to the last bits.
#pragma once
#include <array>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <utility>
#include <vector>

#include "tubempc/core/quantile_sketch.hpp"
#include "tubempc/sim/closed_loop.hpp"
#include "tubempc/sim/rti_timings.hpp"

namespace tubempc {

/// RunResult's counters, by the names the summary and the shard files give them.
inline constexpr std::pair<const char*, int RunResult::*> kRunCounters[] = {
    {"tube_exits", &RunResult::tubeExits},
    {"input_violations", &RunResult::inputViolations},
    {"samples", &RunResult::samples},
    {"rti_failures", &RunResult::rtiFailures},
    {"certification_failures", &RunResult::certificationFailures},
    {"handover_rejects", &RunResult::handoverRejects},
    {"fallbacks", &RunResult::fallbacks},
    {"endless_tubes", &RunResult::endlessTubes},
    {"handover_failures", &RunResult::handoverFailures},
    {"invalid_measurements", &RunResult::invalidMeasurements},
    {"certify_failure_in_tail", &RunResult::certifyFailureInTail},
    {"frozen_samples", &RunResult::frozenSamples},
    {"tail_steps", &RunResult::tailSteps},
    {"terminal_steps", &RunResult::terminalSteps},
    {"expired_steps", &RunResult::expiredSteps},
    {"relaxed_qps", &RunResult::relaxedQps},
    {"softened_samples", &RunResult::softenedSamples}};
inline constexpr std::size_t kRunCounterCount = std::size(kRunCounters);

/// RunResult's events, by the names the summary and the shard files give them.
inline constexpr std::pair<const char*, RunEvent RunResult::*> kRunEvents[] = {
    {"rti_failure", &RunResult::firstRtiFailure},
    {"certification_failure", &RunResult::firstCertifyFailure},
    {"expiry", &RunResult::firstExpiry},
    {"divergence", &RunResult::divergence}};
inline constexpr std::size_t kRunEventCount = std::size(kRunEvents);

struct RunDigest {
  /// The run with the largest value of a figure (the first such run on a tie).
  struct Worst {
    int run = -1;
    double value = -INFINITY;
    void offer(int r, double v) {
      if (v > value || (v == value && (run < 0 || r < run))) {
        run = r;
        value = v;
      }
    }
  };

  /// The runs an event happened in, and its earliest occurrence over them (the lowest run on a
  /// tie): what a collapsed campaign reports as its first cause.
  struct EventRuns {
    std::int64_t runs = 0;
    int firstRun = -1;
    RunEvent first;
    void offer(int r, const RunEvent& e, std::int64_t count = 1) {
      if (!e.happened()) return;
      runs += count;
      if (firstRun < 0 || e.t < first.t || (e.t == first.t && r < firstRun)) {
        firstRun = r;
        first = e;
      }
    }
  };

  std::int64_t runs = 0, violatingRuns = 0;
  std::array<std::int64_t, kRunCounterCount> counters{};  ///< sums, in kRunCounters' order
  std::array<std::int64_t, 3> handoverByMethod{};
  std::array<std::int64_t, 6> certifyFailureByCause{};
  std::array<EventRuns, kRunEventCount> events{};  ///< in kRunEvents' order
  double maxViolation = 0, maxTubeRatio = 0, maxSlack = 0;
  std::vector<double> constraintMax;  ///< per row: max over runs and time
  QuantileSketch finalError, trackingCost, sampleUs, certifyUs;
  RtiTimings<QuantileSketch> rti;  ///< every RTI's timings and status
  /// By the largest constraint excess, tube ratio, final error, tracking cost, fallbacks.
  Worst worstExcess, worstTubeRatio, worstFinalError, worstTrackingCost, mostFallbacks;

  /// The sum over the runs of one of RunResult's counters (a member of kRunCounters).
  std::int64_t total(int RunResult::*f) const {
    for (std::size_t k = 0; k < kRunCounterCount; ++k)
      if (kRunCounters[k].second == f) return counters[k];
    return 0;
  }

  /// Folds run `run` in; runs come in increasing order.
  void add(int run, const RunResult& r) {
    ++runs;
    violatingRuns += r.violated() ? 1 : 0;
    for (std::size_t k = 0; k < kRunCounterCount; ++k) counters[k] += r.*kRunCounters[k].second;
    for (std::size_t i = 0; i < 3; ++i) handoverByMethod[i] += r.handoverByMethod[i];
    for (std::size_t i = 0; i < 6; ++i) certifyFailureByCause[i] += r.certifyFailureByCause[i];
    for (std::size_t k = 0; k < kRunEventCount; ++k) events[k].offer(run, r.*kRunEvents[k].second);
    maxViolation = std::max(maxViolation, std::max(0.0, r.maxExcess));
    maxTubeRatio = std::max(maxTubeRatio, r.maxTubeRatio);
    maxSlack = std::max(maxSlack, r.maxSlack);
    foldMax(constraintMax, r.constraintMax);
    finalError.add(r.finalError);
    trackingCost.add(r.trackingCost);
    for (double t : r.sampleUs) sampleUs.add(t);
    for (double t : r.certifyUs) certifyUs.add(t);
    for (const RtiInfo& i : r.rti) rti.add(i);
    worstExcess.offer(run, r.maxExcess);
    worstTubeRatio.offer(run, r.maxTubeRatio);
    worstFinalError.offer(run, r.finalError);
    worstTrackingCost.offer(run, r.trackingCost);
    mostFallbacks.offer(run, r.fallbacks);
  }

  /// Folds another digest in whose runs all come after this one's.
  void merge(const RunDigest& o) {
    runs += o.runs;
    violatingRuns += o.violatingRuns;
    for (std::size_t k = 0; k < kRunCounterCount; ++k) counters[k] += o.counters[k];
    for (std::size_t i = 0; i < 3; ++i) handoverByMethod[i] += o.handoverByMethod[i];
    for (std::size_t i = 0; i < 6; ++i) certifyFailureByCause[i] += o.certifyFailureByCause[i];
    for (std::size_t k = 0; k < kRunEventCount; ++k)
      events[k].offer(o.events[k].firstRun, o.events[k].first, o.events[k].runs);
    maxViolation = std::max(maxViolation, o.maxViolation);
    maxTubeRatio = std::max(maxTubeRatio, o.maxTubeRatio);
    maxSlack = std::max(maxSlack, o.maxSlack);
    foldMax(constraintMax, o.constraintMax);
    for (const auto& [name, f] : kSketches) (this->*f).merge(o.*f);
    rti.merge(o.rti);
    for (const auto& [name, f] : kWorst) (this->*f).offer((o.*f).run, (o.*f).value);
  }

  /// The sketches and the worst runs by their names in the shard files.
  static const std::pair<const char*, QuantileSketch RunDigest::*> kSketches[4];
  static const std::pair<const char*, Worst RunDigest::*> kWorst[5];

 private:
  static void foldMax(std::vector<double>& to, const std::vector<double>& from) {
    if (to.size() < from.size()) to.resize(from.size(), -INFINITY);
    for (std::size_t k = 0; k < from.size(); ++k) to[k] = std::max(to[k], from[k]);
  }
};

inline const std::pair<const char*, QuantileSketch RunDigest::*> RunDigest::kSketches[4] = {
    {"final_error", &RunDigest::finalError},
    {"tracking_cost", &RunDigest::trackingCost},
    {"sample_us", &RunDigest::sampleUs},
    {"certify_us", &RunDigest::certifyUs}};
inline const std::pair<const char*, RunDigest::Worst RunDigest::*> RunDigest::kWorst[5] = {
    {"max_excess", &RunDigest::worstExcess},
    {"max_tube_ratio", &RunDigest::worstTubeRatio},
    {"final_error", &RunDigest::worstFinalError},
    {"tracking_cost", &RunDigest::worstTrackingCost},
    {"fallbacks", &RunDigest::mostFallbacks}};

}  // namespace tubempc
