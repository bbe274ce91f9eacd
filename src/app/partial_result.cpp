// partial.json of a shard and the merge of shards (app/partial_result.hpp).
#include "tubempc/app/partial_result.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "tubempc/core/error.hpp"

namespace tubempc::app {

using nlohmann::json;

namespace {

constexpr const char* kFormat = "tubempc-partial-1";

json num(double v) {
  if (std::isfinite(v)) return v;
  return std::isnan(v) ? "nan" : v > 0 ? "inf" : "-inf";
}
double toNum(const json& j) {
  if (!j.is_string()) return j.get<double>();
  const std::string s = j.get<std::string>();
  if (s == "inf") return INFINITY;
  if (s == "-inf") return -INFINITY;
  if (s == "nan") return NAN;
  throw InvalidInput("not a number: '" + s + "'");
}
json nums(const std::vector<double>& v) {
  json a = json::array();
  for (double x : v) a.push_back(num(x));
  return a;
}
std::vector<double> toNums(const json& j) {
  std::vector<double> v;
  for (const json& x : j) v.push_back(toNum(x));
  return v;
}

// The scalar fields of RunResult, by name (the samples and arrays are written apart).
const std::pair<const char*, int RunResult::*> kInts[] = {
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
const std::pair<const char*, double RunResult::*> kDoubles[] = {
    {"max_excess", &RunResult::maxExcess},
    {"final_error", &RunResult::finalError},
    {"tracking_cost", &RunResult::trackingCost},
    {"max_tube_ratio", &RunResult::maxTubeRatio},
    {"max_slack", &RunResult::maxSlack}};

template <std::size_t N>
json intArray(const int (&a)[N]) {
  return std::vector<int>(a, a + N);
}
template <std::size_t N>
void readIntArray(const json& j, int (&a)[N]) {
  if (j.size() != N) throw InvalidInput("an array has the wrong length");
  for (std::size_t i = 0; i < N; ++i) a[i] = j[i].get<int>();
}

json rtiJson(const RtiInfo& i) {
  return json::array({static_cast<int>(i.status), static_cast<int>(i.qpStatus), i.qpIterations,
                      num(i.stepLength), num(i.stepNorm), num(i.tIntegrate), num(i.tCondense),
                      num(i.tPrepare), num(i.tQp), num(i.tFeedback), num(i.cost), num(i.violation),
                      i.relaxed});
}
RtiInfo rtiFromJson(const json& j) {
  if (j.size() != 13) throw InvalidInput("an RTI record has the wrong length");
  RtiInfo i;
  i.status = static_cast<RtiStatus>(j[0].get<int>());
  i.qpStatus = static_cast<QpStatus>(j[1].get<int>());
  i.qpIterations = j[2].get<int>();
  double* d[] = {&i.stepLength, &i.stepNorm,  &i.tIntegrate, &i.tCondense, &i.tPrepare,
                 &i.tQp,        &i.tFeedback, &i.cost,       &i.violation};
  for (int k = 0; k < 9; ++k) *d[k] = toNum(j[3 + k]);
  i.relaxed = j[12].get<bool>();
  return i;
}

json tubeRowJson(const TubeRow& w) { return {w.sample, num(w.t), nums(w.q), nums(w.Qdiag)}; }
TubeRow tubeRowFromJson(const json& w) {
  return {w.at(0).get<int>(), toNum(w.at(1)), toNums(w.at(2)), toNums(w.at(3))};
}

json runJson(const RunResult& r) {
  json j;
  for (const auto& [k, f] : kInts) j[k] = r.*f;
  for (const auto& [k, f] : kDoubles) j[k] = num(r.*f);
  j["constraint_max"] = nums(r.constraintMax);
  j["handover_by_method"] = intArray(r.handoverByMethod);
  j["certify_failure_by_cause"] = intArray(r.certifyFailureByCause);
  j["rti"] = json::array();
  for (const RtiInfo& i : r.rti) j["rti"].push_back(rtiJson(i));
  j["sample_us"] = nums(r.sampleUs);
  j["certify_us"] = nums(r.certifyUs);
  j["rows"] = json::array();
  for (const TrajectoryRow& w : r.rows)
    j["rows"].push_back({num(w.t), nums(w.x), nums(w.u), nums(w.q), nums(w.Qdiag)});
  j["tubes"] = json::array();
  for (const TubeRow& w : r.tubes) j["tubes"].push_back(tubeRowJson(w));
  return j;
}
RunResult runFromJson(const json& j) {
  RunResult r;
  for (const auto& [k, f] : kInts) r.*f = j.at(k).get<int>();
  for (const auto& [k, f] : kDoubles) r.*f = toNum(j.at(k));
  r.constraintMax = toNums(j.at("constraint_max"));
  readIntArray(j.at("handover_by_method"), r.handoverByMethod);
  readIntArray(j.at("certify_failure_by_cause"), r.certifyFailureByCause);
  for (const json& i : j.at("rti")) r.rti.push_back(rtiFromJson(i));
  r.sampleUs = toNums(j.at("sample_us"));
  r.certifyUs = toNums(j.at("certify_us"));
  for (const json& w : j.at("rows"))
    r.rows.push_back(
        {toNum(w.at(0)), toNums(w.at(1)), toNums(w.at(2)), toNums(w.at(3)), toNums(w.at(4))});
  for (const json& w : j.at("tubes")) r.tubes.push_back(tubeRowFromJson(w));
  return r;
}

json controllerJson(const ControllerResult& c, int first, int last, bool nominal) {
  json j{{"ran", c.ran}};
  if (!c.ran) return j;
  if (nominal) j["nominal"] = runJson(c.nominal);
  j["runs"] = json::array();
  for (int r = first; r < last; ++r) j["runs"].push_back(runJson(c.runs[r]));
  return j;
}
void readController(const json& j, int runs, int first, int last, bool nominal,
                    ControllerResult& c) {
  c.ran = j.at("ran").get<bool>();
  if (!c.ran) return;
  c.runs.resize(static_cast<std::size_t>(runs));
  if (nominal) c.nominal = runFromJson(j.at("nominal"));
  const json& rs = j.at("runs");
  if (static_cast<int>(rs.size()) != last - first)
    throw InvalidInput("the shard holds " + std::to_string(rs.size()) + " runs, not " +
                       std::to_string(last - first));
  for (int r = first; r < last; ++r) c.runs[r] = runFromJson(rs[r - first]);
}

}  // namespace

json partialJson(const RunOutcome& o) {
  const int runs = o.runs;
  const auto [first, last] = shardRuns(runs, o.shard, o.shards);
  const bool lead = o.shard == 0;
  json j{{"format", kFormat},
         {"config_toml", o.configToml},
         {"config", o.configName},
         {"controller", o.controller},
         {"shard", o.shard},
         {"shards", o.shards},
         {"runs", runs},
         {"first_run", first},
         {"last_run", last},
         {"record_runs", o.recordRuns},
         {"record_every", o.recordEvery},
         {"jobs", o.jobs},
         {"elapsed_s", o.elapsedS},
         {"ce", controllerJson(o.result.ce, first, last, lead)},
         {"tube", controllerJson(o.result.tube, first, last, lead)}};
  if (lead) {
    j["initial_tube"] = json::array();
    for (const TubeRow& w : o.result.initialTube) j["initial_tube"].push_back(tubeRowJson(w));
    const Percentiles& p = o.result.muNs;
    j["mu_ns"] = {num(p.median), num(p.p99), num(p.max), num(p.mean), p.count};
  }
  return j;
}

RunOutcome partialFromJson(const json& j, const std::string& source) {
  try {
    if (!j.is_object() || j.value("format", "") != kFormat)
      throw InvalidInput("not a shard's partial result (no \"format\": \"" + std::string(kFormat) +
                         "\")");
    RunOutcome o;
    o.configToml = j.at("config_toml").get<std::string>();
    o.configName = j.at("config").get<std::string>();
    o.controller = j.at("controller").get<std::string>();
    o.shard = j.at("shard").get<int>();
    o.shards = j.at("shards").get<int>();
    o.recordRuns = j.at("record_runs").get<int>();
    o.recordEvery = j.at("record_every").get<double>();
    o.jobs = j.at("jobs").get<int>();
    o.elapsedS = j.at("elapsed_s").get<double>();
    const int runs = o.runs = j.at("runs").get<int>();
    if (o.shards < 1 || o.shard < 0 || o.shard >= o.shards || runs < 0)
      throw InvalidInput("shard " + std::to_string(o.shard) + " of " + std::to_string(o.shards) +
                         " with " + std::to_string(runs) + " runs does not exist");
    const auto [first, last] = shardRuns(runs, o.shard, o.shards);
    if (j.at("first_run").get<int>() != first || j.at("last_run").get<int>() != last)
      throw InvalidInput("its run range is not shard " + std::to_string(o.shard) + "'s");
    const bool lead = o.shard == 0;
    readController(j.at("ce"), runs, first, last, lead, o.result.ce);
    readController(j.at("tube"), runs, first, last, lead, o.result.tube);
    if (lead) {
      for (const json& w : j.at("initial_tube")) o.result.initialTube.push_back(tubeRowFromJson(w));
      const json& p = j.at("mu_ns");
      o.result.muNs = {toNum(p.at(0)), toNum(p.at(1)), toNum(p.at(2)), toNum(p.at(3)),
                       p.at(4).get<int>()};
    }
    return o;
  } catch (const InvalidInput& e) {
    throw InvalidInput("merge: " + source + ": " + e.what());
  } catch (const json::exception& e) {
    throw InvalidInput("merge: " + source + ": not a shard's partial result (" + e.what() + ")");
  }
}

RunOutcome mergePartials(std::vector<RunOutcome> parts) {
  if (parts.empty()) throw InvalidInput("merge: no shards given");
  std::sort(parts.begin(), parts.end(),
            [](const RunOutcome& a, const RunOutcome& b) { return a.shard < b.shard; });
  const int n = parts.front().shards;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const RunOutcome& p = parts[i];
    const std::string name = "shard " + std::to_string(p.shard) + "/" + std::to_string(p.shards);
    if (p.shards != n)
      throw InvalidInput("merge: " + name + " is of a campaign in " + std::to_string(p.shards) +
                         " shards, the first in " + std::to_string(n));
    if (i > 0 && p.shard == parts[i - 1].shard)
      throw InvalidInput("merge: " + name + " is given twice");
    if (p.configToml != parts.front().configToml || p.controller != parts.front().controller ||
        p.runs != parts.front().runs || p.recordRuns != parts.front().recordRuns ||
        p.recordEvery != parts.front().recordEvery)
      throw InvalidInput("merge: " + name +
                         " ran another scenario, controller or recording than shard " +
                         std::to_string(parts.front().shard));
  }
  for (int s = 0; s < n; ++s)
    if (s >= static_cast<int>(parts.size()) || parts[static_cast<std::size_t>(s)].shard != s)
      throw InvalidInput("merge: shard " + std::to_string(s) + "/" + std::to_string(n) +
                         " is missing");
  RunOutcome m = std::move(parts.front());
  m.shard = 0;
  m.shards = 1;
  m.mergedShards = n;
  for (std::size_t i = 1; i < parts.size(); ++i) {
    RunOutcome& p = parts[i];
    const auto [first, last] = shardRuns(m.runs, p.shard, n);
    for (auto [to, from] :
         {std::pair{&m.result.ce, &p.result.ce}, std::pair{&m.result.tube, &p.result.tube}})
      if (to->ran)
        for (int r = first; r < last; ++r) to->runs[r] = std::move(from->runs[r]);
    m.jobs += p.jobs;
    m.elapsedS += p.elapsedS;
  }
  return m;
}

}  // namespace tubempc::app
