// partial.json of a shard and the merge of shards (app/partial_result.hpp).
#include "tubempc/app/partial_result.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <utility>

#include "tubempc/core/error.hpp"

namespace tubempc::app {

using nlohmann::json;

namespace {

constexpr const char* kFormat = "tubempc-partial-3";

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

// The scalar fields of RunResult by name (its counters are sim/run_digest.hpp's kRunCounters).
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

json eventJson(const RunEvent& e) { return {num(e.t), e.code}; }
RunEvent eventFromJson(const json& j) {
  if (j.size() != 2) throw InvalidInput("an event has the wrong length");
  return {toNum(j[0]), j[1].get<int>()};
}

json tubeRowJson(const TubeRow& w) { return {w.sample, num(w.t), nums(w.q), nums(w.Qdiag)}; }
TubeRow tubeRowFromJson(const json& w) {
  return {w.at(0).get<int>(), toNum(w.at(1)), toNums(w.at(2)), toNums(w.at(3))};
}

json runJson(const RunResult& r) {
  json j;
  for (const auto& [k, f] : kRunCounters) j[k] = r.*f;
  for (const auto& [k, f] : kDoubles) j[k] = num(r.*f);
  j["constraint_max"] = nums(r.constraintMax);
  j["handover_by_method"] = intArray(r.handoverByMethod);
  j["certify_failure_by_cause"] = intArray(r.certifyFailureByCause);
  for (const auto& [k, f] : kRunEvents) j["events"][k] = eventJson(r.*f);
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
  for (const auto& [k, f] : kRunCounters) r.*f = j.at(k).get<int>();
  for (const auto& [k, f] : kDoubles) r.*f = toNum(j.at(k));
  r.constraintMax = toNums(j.at("constraint_max"));
  readIntArray(j.at("handover_by_method"), r.handoverByMethod);
  readIntArray(j.at("certify_failure_by_cause"), r.certifyFailureByCause);
  for (const auto& [k, f] : kRunEvents) r.*f = eventFromJson(j.at("events").at(k));
  for (const json& i : j.at("rti")) r.rti.push_back(rtiFromJson(i));
  r.sampleUs = toNums(j.at("sample_us"));
  r.certifyUs = toNums(j.at("certify_us"));
  for (const json& w : j.at("rows"))
    r.rows.push_back(
        {toNum(w.at(0)), toNums(w.at(1)), toNums(w.at(2)), toNums(w.at(3)), toNums(w.at(4))});
  for (const json& w : j.at("tubes")) r.tubes.push_back(tubeRowFromJson(w));
  return r;
}

json sketchJson(const QuantileSketch& q) {
  const QuantileSketch::State s = q.state();
  const auto store = [](const QuantileSketch::Store& st) { return json{st.first, st.counts}; };
  return {{"relative_error", s.relativeError},
          {"counts", {s.count, s.nan, s.zero, s.posInf, s.negInf}},
          {"min", num(s.min)},
          {"max", num(s.max)},
          {"sum", {num(s.sum), num(s.comp)}},
          {"positive", store(s.pos)},
          {"negative", store(s.neg)}};
}
QuantileSketch sketchFromJson(const json& j) {
  QuantileSketch::State s;
  s.relativeError = j.at("relative_error").get<double>();
  const json& c = j.at("counts");
  if (c.size() != 5) throw InvalidInput("a sketch's counts have the wrong length");
  std::int64_t* n[] = {&s.count, &s.nan, &s.zero, &s.posInf, &s.negInf};
  for (std::size_t k = 0; k < 5; ++k) *n[k] = c[k].get<std::int64_t>();
  s.min = toNum(j.at("min"));
  s.max = toNum(j.at("max"));
  s.sum = toNum(j.at("sum").at(0));
  s.comp = toNum(j.at("sum").at(1));
  for (auto [to, key] : {std::pair{&s.pos, "positive"}, std::pair{&s.neg, "negative"}}) {
    to->first = j.at(key).at(0).get<int>();
    to->counts = j.at(key).at(1).get<std::vector<std::int64_t>>();
  }
  try {
    return QuantileSketch::fromState(s);
  } catch (const std::invalid_argument& e) {
    throw InvalidInput(e.what());
  }
}

template <std::size_t N>
json int64Array(const std::array<std::int64_t, N>& a) {
  return std::vector<std::int64_t>(a.begin(), a.end());
}
template <std::size_t N>
void readInt64Array(const json& j, std::array<std::int64_t, N>& a) {
  if (j.size() != N) throw InvalidInput("an array has the wrong length");
  for (std::size_t i = 0; i < N; ++i) a[i] = j[i].get<std::int64_t>();
}

json digestJson(const RunDigest& d) {
  json counters = json::object();
  for (std::size_t k = 0; k < kRunCounterCount; ++k)
    counters[kRunCounters[k].first] = d.counters[k];
  json sketches = json::object(), worst = json::object();
  for (const auto& [name, f] : RunDigest::kSketches) sketches[name] = sketchJson(d.*f);
  for (const auto& [name, f] : RtiTimings<QuantileSketch>::kColumns)
    sketches[name] = sketchJson(d.rti.*f);
  for (const auto& [name, f] : RunDigest::kWorst) worst[name] = {(d.*f).run, num((d.*f).value)};
  json events = json::object();
  for (std::size_t k = 0; k < kRunEventCount; ++k)
    events[kRunEvents[k].first] = {d.events[k].runs, d.events[k].firstRun,
                                   eventJson(d.events[k].first)};
  return {{"runs", d.runs},
          {"violating_runs", d.violatingRuns},
          {"counters", counters},
          {"handover_by_method", int64Array(d.handoverByMethod)},
          {"certify_failure_by_cause", int64Array(d.certifyFailureByCause)},
          {"max", {num(d.maxViolation), num(d.maxTubeRatio), num(d.maxSlack)}},
          {"constraint_max", nums(d.constraintMax)},
          {"sketches", sketches},
          {"failed_rtis", d.rti.failed},
          {"rtis_by_status", int64Array(d.rti.byStatus)},
          {"worst", worst},
          {"events", events}};
}
RunDigest digestFromJson(const json& j) {
  RunDigest d;
  d.runs = j.at("runs").get<std::int64_t>();
  d.violatingRuns = j.at("violating_runs").get<std::int64_t>();
  for (std::size_t k = 0; k < kRunCounterCount; ++k)
    d.counters[k] = j.at("counters").at(kRunCounters[k].first).get<std::int64_t>();
  readInt64Array(j.at("handover_by_method"), d.handoverByMethod);
  readInt64Array(j.at("certify_failure_by_cause"), d.certifyFailureByCause);
  const json& m = j.at("max");
  d.maxViolation = toNum(m.at(0));
  d.maxTubeRatio = toNum(m.at(1));
  d.maxSlack = toNum(m.at(2));
  d.constraintMax = toNums(j.at("constraint_max"));
  for (const auto& [name, f] : RunDigest::kSketches)
    d.*f = sketchFromJson(j.at("sketches").at(name));
  for (const auto& [name, f] : RtiTimings<QuantileSketch>::kColumns)
    d.rti.*f = sketchFromJson(j.at("sketches").at(name));
  d.rti.failed = j.at("failed_rtis").get<std::int64_t>();
  readInt64Array(j.at("rtis_by_status"), d.rti.byStatus);
  for (const auto& [name, f] : RunDigest::kWorst) {
    const json& w = j.at("worst").at(name);
    d.*f = {w.at(0).get<int>(), toNum(w.at(1))};
  }
  for (std::size_t k = 0; k < kRunEventCount; ++k) {
    const json& e = j.at("events").at(kRunEvents[k].first);
    d.events[k] = {e.at(0).get<std::int64_t>(), e.at(1).get<int>(), eventFromJson(e.at(2))};
  }
  return d;
}

// A controller's part of a shard: its digest of runs [first, last), its recorded runs in that
// range and, for shard 0, the nominal run.
json controllerJson(const ControllerResult& c, int first, int last, bool nominal) {
  json j{{"ran", c.ran}};
  if (!c.ran) return j;
  if (nominal) j["nominal"] = runJson(c.nominal);
  j["digest"] = digestJson(c.digest);
  j["recorded"] = json::array();
  for (int r = first; r < std::min<int>(last, static_cast<int>(c.recorded.size())); ++r)
    j["recorded"].push_back(runJson(c.recorded[static_cast<std::size_t>(r)]));
  return j;
}
void readController(const json& j, int recorded, int first, int last, bool nominal,
                    ControllerResult& c) {
  c.ran = j.at("ran").get<bool>();
  if (!c.ran) return;
  if (nominal) c.nominal = runFromJson(j.at("nominal"));
  c.digest = digestFromJson(j.at("digest"));
  if (c.digest.runs != last - first)
    throw InvalidInput("the shard holds " + std::to_string(c.digest.runs) + " runs, not " +
                       std::to_string(last - first));
  c.recorded.resize(static_cast<std::size_t>(recorded));
  const json& rs = j.at("recorded");
  const int n = std::max(0, std::min(last, recorded) - first);
  if (static_cast<int>(rs.size()) != n)
    throw InvalidInput("the shard holds " + std::to_string(rs.size()) + " recorded runs, not " +
                       std::to_string(n));
  for (int r = first; r < first + n; ++r)
    c.recorded[static_cast<std::size_t>(r)] = runFromJson(rs[static_cast<std::size_t>(r - first)]);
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
    const int recorded = recordedRuns(runs, o.recordRuns);
    readController(j.at("ce"), recorded, first, last, lead, o.result.ce);
    readController(j.at("tube"), recorded, first, last, lead, o.result.tube);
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
      if (to->ran) {
        to->digest.merge(from->digest);
        for (int r = first; r < std::min<int>(last, static_cast<int>(to->recorded.size())); ++r)
          to->recorded[static_cast<std::size_t>(r)] =
              std::move(from->recorded[static_cast<std::size_t>(r)]);
      }
    m.jobs += p.jobs;
    m.elapsedS += p.elapsedS;
  }
  return m;
}

}  // namespace tubempc::app
