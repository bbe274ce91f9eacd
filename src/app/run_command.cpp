// `tubempc run`: the paper's experiment for a scenario (docs/run.md). Everything is computed
// before anything is written; the files are then written into DIR/.partial and moved into DIR
// one by one, so that a failed run leaves DIR as it was.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>
#include <utility>

#include "tubempc/app/campaign.hpp"
#include "tubempc/app/commands.hpp"
#include "tubempc/app/partial_result.hpp"
#include "tubempc/app/report.hpp"
#include "tubempc/app/rti_samples.hpp"
#include "tubempc/app/run_verdict.hpp"
#include "tubempc/compose/dispatch.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/core/timer.hpp"
#include "tubempc/embedded.hpp"
#include "tubempc/scenario/config_keys.hpp"
#include "tubempc/scenario/model_registry.hpp"
#include "tubempc/sim/memory_estimate.hpp"
#include "tubempc/sim/scenario_run.hpp"

namespace tubempc::app {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// The outcome of one controller over its disturbed runs (the nominal run reported apart), from
// its digest: counts and extremes exact, percentiles from the sketches (docs/run.md).
json controllerJson(const ControllerResult& c, bool tube, double exitTol) {
  const RunDigest& d = c.digest;
  const auto sum = [&](int RunResult::*f) { return d.total(f); };
  json j = rtiTableJson(d.rti);
  j["rti_status"] = rtiStatusJson(d.rti);
  j["violating_runs"] = d.violatingRuns;
  j["max_violation"] = d.maxViolation;
  j["constraint_max"] = d.constraintMax;
  j["final_error"] = percentileJson(d.finalError.percentiles());
  j["tracking_cost"] = percentileJson(d.trackingCost.percentiles());
  j["tracking_cost"]["mean"] = d.trackingCost.mean();
  // Run r of the recorded sample, under the same disturbance in every mode.
  std::vector<double> recordedCost;
  for (const RunResult& r : c.recorded) recordedCost.push_back(r.trackingCost);
  j["tracking_cost_per_run"] = recordedCost;
  json worst = json::object();
  for (const auto& [name, f] : RunDigest::kWorst) {
    if (!tube && f == &RunDigest::worstTubeRatio) continue;
    if ((d.*f).run >= 0) worst[name] = {{"run", (d.*f).run}, {"value", (d.*f).value}};
  }
  j["worst_runs"] = worst;
  j["percentile_error"] = d.finalError.relativeError();
  j["input_bound_violations"] = sum(&RunResult::inputViolations);
  j["fallbacks"] = sum(&RunResult::fallbacks);
  j["rti_failures"] = sum(&RunResult::rtiFailures);
  j["samples"] = sum(&RunResult::samples);
  j["sample_us"] = percentileJson(d.sampleUs.percentiles());
  // When each kind of trouble first happened, and what it was: the verdict's first cause.
  json events = json::object();
  for (std::size_t k = 0; k < kRunEventCount; ++k) {
    const auto [name, f] = kRunEvents[k];
    const bool rti = f == &RunResult::firstRtiFailure, cert = f == &RunResult::firstCertifyFailure;
    if (!tube && (cert || f == &RunResult::firstExpiry)) continue;  // the tube's alone
    const RunDigest::EventRuns& e = d.events[k];
    json& ej = events[name] = {{"runs", e.runs}};
    if (e.firstRun < 0) continue;
    ej["first"] = {{"run", e.firstRun}, {"t", e.first.t}};
    if (rti) ej["first"]["cause"] = to_string(static_cast<RtiStatus>(e.first.code));
    if (cert) ej["first"]["cause"] = to_string(static_cast<CertifyStatus>(e.first.code));
  }
  j["events"] = events;
  const RunResult& n = c.nominal;
  j["nominal"] = {
      {"violated", n.violated()},          {"max_violation", std::max(0.0, n.maxExcess)},
      {"constraint_max", n.constraintMax}, {"final_error", n.finalError},
      {"tracking_cost", n.trackingCost},   {"fallbacks", n.fallbacks}};
  if (!tube) {
    // Past the wall the hard CE QP is infeasible (relaxed) and the soft one cuts into it
    // (softened): neither is a plain "ok" sample.
    j["relaxed_qps"] = sum(&RunResult::relaxedQps);
    j["softened_samples"] = sum(&RunResult::softenedSamples);
    j["max_slack"] = d.maxSlack;
    j["nominal"]["relaxed_qps"] = n.relaxedQps;
    j["nominal"]["softened_samples"] = n.softenedSamples;
    j["nominal"]["samples"] = n.samples;
  }
  if (tube) {
    j["tube_exits"] = sum(&RunResult::tubeExits);
    j["max_tube_ratio"] = d.maxTubeRatio;
    j["exit_tol"] = exitTol;
    j["certification_failures"] = sum(&RunResult::certificationFailures);
    j["handover_rejects"] = sum(&RunResult::handoverRejects);
    j["expired_steps"] = sum(&RunResult::expiredSteps);
    j["certify_us"] = percentileJson(d.certifyUs.percentiles());
    json causes = json::object();
    for (int i = 1; i < 6; ++i)
      causes[to_string(static_cast<CertifyStatus>(i))] = d.certifyFailureByCause[i];
    j["certification_failures_by_cause"] = causes;
    j["certification_failures_in_tail"] = sum(&RunResult::certifyFailureInTail);
    j["handover"] = {{"enclose", d.handoverByMethod[0]},
                     {"inherit", d.handoverByMethod[1]},
                     {"fuse", d.handoverByMethod[2]},
                     {"no_set", sum(&RunResult::handoverFailures)},
                     {"rejects", sum(&RunResult::handoverRejects)}};
    j["tail_steps"] = sum(&RunResult::tailSteps);
    j["terminal_set_steps"] = sum(&RunResult::terminalSteps);
    j["tubes_ending_in_terminal_set"] = sum(&RunResult::endlessTubes);
    j["invalid_measurements"] = sum(&RunResult::invalidMeasurements);
    j["nominal"]["tube_exits"] = n.tubeExits;
    j["nominal"]["max_tube_ratio"] = n.maxTubeRatio;
  }
  return j;
}

// What the figures and the report need to know about the model (docs/run.md).
json modelJson(const ScenarioConfig& c) {
  const ModelInfo info = findModel(c.model.name).info(c);
  auto quantities = [](const std::vector<Quantity>& v) {
    json a = json::array();
    for (const Quantity& q : v) a.push_back({{"name", q.name}, {"unit", q.unit}});
    return a;
  };
  json rows = json::array();
  for (Eigen::Index k = 0; k < info.C.cols(); ++k)
    rows.push_back(
        {{"text", info.constraintText(static_cast<int>(k))},
         {"C", std::vector<double>(info.C.col(k).data(), info.C.col(k).data() + info.C.rows())},
         {"c", info.c(k)}});
  json weighted = json::array();
  for (Eigen::Index i = 0; i < c.task.Pdiag.size(); ++i)
    if (c.task.Pdiag(i) > 0) weighted.push_back(i);
  return {{"name", c.model.name},
          {"time_unit", info.timeUnit},
          {"paper_model", info.paperModel},
          {"states", quantities(info.states)},
          {"inputs", quantities(info.inputs)},
          {"constraints", rows},
          {"weighted_states", weighted},
          {"plot_states", {info.plotStates[0], info.plotStates[1]}}};
}

class CsvWriter {
 public:
  explicit CsvWriter(const fs::path& p) : path_(p), f_(std::fopen(p.c_str(), "w")) {
    if (!f_) throw InvalidInput("run: cannot write " + p.string());
  }
  ~CsvWriter() {
    if (f_) std::fclose(f_);
  }
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;
  /// The header line: the fixed columns, then each {prefix, count} as prefix1..prefixN.
  void header(std::string h, std::initializer_list<std::pair<char, int>> groups) {
    for (const auto& [prefix, count] : groups)
      for (int i = 1; i <= count; ++i) h += std::string(",") + prefix + std::to_string(i);
    std::fprintf(f_, "%s\n", h.c_str());
  }
  void begin(const char* s) { std::fprintf(f_, "%s", s); }
  void begin(int run) { std::fprintf(f_, "%d", run); }
  void num(double v) { std::fprintf(f_, ",%.10g", v); }
  void nums(const std::vector<double>& v) {
    for (double d : v) num(d);
  }
  void end() { std::fputc('\n', f_); }
  void close() {
    const bool bad = std::ferror(f_) != 0;
    if (std::fclose(f_) != 0 || bad) {
      f_ = nullptr;
      throw InvalidInput("run: error writing " + path_.string());
    }
    f_ = nullptr;
  }

 private:
  fs::path path_;
  std::FILE* f_;
};

void writeTrajectories(const fs::path& p, const ControllerResult& c, bool tube, int nx, int nu) {
  CsvWriter w(p);
  if (tube)
    w.header("run,t", {{'x', nx}, {'u', nu}, {'q', nx}, {'Q', nx}});
  else
    w.header("run,t", {{'x', nx}, {'u', nu}});
  auto put = [&](int run, const RunResult& r) {
    for (const TrajectoryRow& row : r.rows) {
      w.begin(run);
      w.num(row.t);
      w.nums(row.x);
      w.nums(row.u);
      if (tube) {
        w.nums(row.q);
        w.nums(row.Qdiag);
      }
      w.end();
    }
  };
  put(-1, c.nominal);
  for (std::size_t r = 0; r < c.recorded.size(); ++r) put(static_cast<int>(r), c.recorded[r]);
  w.close();
}

void writeTubes(const fs::path& p, const ScenarioResult& res, int nx) {
  CsvWriter w(p);
  w.header("kind,run,sample,t", {{'q', nx}, {'Q', nx}});
  for (const auto& [kind, rows] :
       {std::pair<const char*, const std::vector<TubeRow>*>{"initial", &res.initialTube},
        {"published", &res.tube.nominal.tubes}}) {
    for (const TubeRow& row : *rows) {
      w.begin(kind);
      w.begin((",-1," + std::to_string(row.sample)).c_str());
      w.num(row.t);
      w.nums(row.q);
      w.nums(row.Qdiag);
      w.end();
    }
  }
  w.close();
}

void writeText(const fs::path& p, const std::string& text) {
  std::ofstream f(p);
  f << text;
  f.close();
  if (!f) throw InvalidInput("run: cannot write " + p.string());
}

std::string quoted(const fs::path& p) {
  std::string s = "'";
  for (char ch : p.string()) s += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return s + "'";
}

// Draws the figures with Debian's python3 (which has python3-matplotlib); returns the names of
// the PNGs written and a note when figures are missing.
// dir/figures.py must exist.
std::vector<std::string> drawFigures(const fs::path& dir, std::string& note) {
  const fs::path script = dir / "figures.py";
  const char* python = fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const std::string cmd = std::string(python) + " " + quoted(script) + " " + quoted(dir) + " > " +
                          quoted(dir / "figures.log") + " 2>&1";
  const int rc = std::system(cmd.c_str());
  const int code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  if (code == 3)
    note = "matplotlib is not installed (apt-get install python3-matplotlib): no figures";
  else if (code != 0)
    note = "figures.py failed (exit " + std::to_string(code) + "): see figures.log";
  std::vector<std::string> pngs;
  for (const char* f :
       {"fig2_ce.png", "fig3_initial_tube.png", "fig4_tube_mpc.png", "constraints.png"})
    if (fs::exists(dir / f)) pngs.emplace_back(f);
  return pngs;
}

ScenarioConfig resolveConfig(const RunArgs& a) {
  ScenarioConfig cfg = a.config.empty() ? defaultScenario() : loadScenario(a.config);
  if (a.runs >= 0) cfg.sim.runs = a.runs;
  if (a.seed >= 0) cfg.sim.seed = static_cast<std::uint64_t>(a.seed);
  return cfg;
}

// The output directory must be creatable: found out now, not after the whole run.
void checkOutDir(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InvalidInput("run: --out " + dir.string() + " exists and is not a directory");
  fs::path p = fs::absolute(dir, ec);
  while (!fs::exists(p, ec) && p.has_relative_path()) p = p.parent_path();
  if (!fs::is_directory(p, ec))
    throw InvalidInput("run: --out " + dir.string() + ": " + p.string() + " is not a directory");
  if (access(p.c_str(), W_OK | X_OK) != 0)
    throw InvalidInput("run: --out " + dir.string() + ": cannot write into " + p.string());
}

// "I/N" of --shard as (I, N); throws InvalidInput for anything else.
std::pair<int, int> parseShard(const std::string& s) {
  const auto slash = s.find('/');
  int i = -1, n = -1;
  try {
    std::size_t a = 0, b = 0;
    if (slash != std::string::npos) {
      i = std::stoi(s.substr(0, slash), &a);
      n = std::stoi(s.substr(slash + 1), &b);
    }
    if (a != slash || b != s.size() - slash - 1) i = n = -1;
  } catch (const std::exception&) {
    i = n = -1;
  }
  if (n < 1 || n > limits::kMaxShards || i < 0 || i >= n)
    throw InvalidInput("run: --shard must be I/N with 0 <= I < N <= " +
                       std::to_string(limits::kMaxShards) + " (got '" + s + "')");
  return {i, n};
}

// Writes a partial result into dir/partial.json (staged, then moved into place).
void writePartial(const fs::path& dir, const RunOutcome& o) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InvalidInput("run: cannot create " + dir.string() + ": " + ec.message());
  writeText(dir / "partial.json.tmp", partialJson(o).dump() + "\n");
  fs::rename(dir / "partial.json.tmp", dir / "partial.json", ec);
  if (ec) throw InvalidInput("run: cannot write " + (dir / "partial.json").string());
}

}  // namespace

ScenarioRunOptions campaignOptions(ScenarioConfig& cfg, const std::string& controller, int jobs,
                                   const std::string& source) {
  if (controller != "ce" && controller != "tube" && controller != "both" && controller != "tube-zo")
    throw InvalidInput("run: controller (--controller) must be ce, tube, tube-zo or both (got '" +
                       controller + "')");
  if (controller == "tube-zo") cfg.tube.mode = TubeMode::ZeroOrder;
  validateScenario(cfg, source);
  if (jobs < 0 || jobs > limits::kMaxJobs)
    throw InvalidInput("run: jobs (--jobs) must be in 0.." + std::to_string(limits::kMaxJobs));
  ScenarioRunOptions opt;
  opt.jobs = jobs > 0 ? jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  opt.jobs = std::min(opt.jobs, limits::kMaxJobs);
  opt.ce = controller == "ce" || controller == "both";
  opt.tube = controller != "ce";
  return opt;
}

RunOutcome runCampaign(const ScenarioConfig& cfg, const ScenarioRunOptions& opt,
                       const std::string& configName, const std::string& controller) {
  Stopwatch clock;
  RunOutcome o;
  o.result = runScenario(cfg, opt);
  o.configToml = toToml(cfg);
  o.configName = configName;
  o.controller = controller;
  o.runs = cfg.sim.runs;
  o.shard = opt.shard;
  o.shards = opt.shards;
  o.recordRuns = opt.recordRuns;
  o.recordEvery = opt.recordEvery;
  o.jobs = opt.jobs;
  o.elapsedS = clock.us() * 1e-6;
  return o;
}

json runSummary(const ScenarioConfig& cfg, const RunOutcome& o) {
  const ScenarioResult& res = o.result;
  json s{{"scenario", cfg.scenario},
         {"runs", cfg.sim.runs},
         {"seed", cfg.sim.seed},
         {"model", modelJson(cfg)},
         {"duration", cfg.sim.duration},
         {"recorded_runs", recordedRuns(cfg.sim.runs, o.recordRuns)},
         {"jobs", o.jobs},
         {"config", o.configName},
         {"settings", summarySettings(cfg)},
         {"elapsed_s", o.elapsedS}};
  if (o.mergedShards > 0) s["merged_shards"] = o.mergedShards;
  const std::string unit = s["model"].value("time_unit", "");
  if (res.ce.ran) {
    json& c = s["ce"] = controllerJson(res.ce, false, cfg.sim.exitTol);
    c["verdict"] = runVerdict(c, false, cfg.sim.runs, unit);
  }
  if (res.tube.ran) {
    json& t = s[tubeKey(cfg)] = controllerJson(res.tube, true, cfg.sim.exitTol);
    t["feedback_law_ns"] = {{"median", res.muNs.median}, {"p99", res.muNs.p99}};
    t["verdict"] = runVerdict(t, true, cfg.sim.runs, unit);
  }
  return s;
}

int runRun(const RunArgs& a, std::ostream& out, std::ostream& err) {
  ScenarioConfig cfg = resolveConfig(a);
  const std::string source = a.config.empty() ? "embedded default" : a.config;
  ScenarioRunOptions opt = campaignOptions(cfg, a.controller, a.jobs, source);
  if (a.recordRuns >= 0) opt.recordRuns = a.recordRuns;
  const auto [shard, shards] = a.shard.empty() ? std::pair{0, 1} : parseShard(a.shard);
  fs::path dir = a.out.empty() ? fs::path("results") / cfg.scenario : fs::path(a.out);
  if (a.out.empty() && !a.shard.empty())
    dir /= "shard-" + std::to_string(shard) + "-of-" + std::to_string(shards);
  checkOutDir(dir);
  opt.shard = shard;
  opt.shards = shards;
  checkMemory(cfg, {opt.jobs, opt.ce, opt.tube, opt.recordRuns, opt.recordEvery}, source);
  std::mutex progressMutex;
  Stopwatch clock;
  double lastPrint = -1;
  // A terminal gets one updating line; a log gets a line every 10 s.
  const bool tty = &err == &std::cerr && isatty(2);
  const double every = tty ? 0.5 : 10.0;
  if (a.progress)
    opt.progress = [&](int done, int total) {
      std::lock_guard<std::mutex> g(progressMutex);
      const double t = clock.us() * 1e-6;
      if (done < total && t - lastPrint < every) return;
      lastPrint = t;
      err << (tty ? "\r" : "") << "run: " << done << "/" << total << " closed loops, " << std::fixed
          << std::setprecision(0) << t << " s" << (done == total || !tty ? "\n" : "") << std::flush;
    };
  const auto [first, last] = shardRuns(cfg.sim.runs, shard, shards);
  if (a.progress)
    err << "run: scenario '" << cfg.scenario << "', " << cfg.sim.runs
        << " disturbed runs + 1 nominal per controller, " << opt.jobs << " worker(s)"
        << (shards > 1 ? ", shard " + std::to_string(shard) + "/" + std::to_string(shards) +
                             ": runs " + std::to_string(first) + ".." + std::to_string(last - 1) +
                             (shard == 0 ? " and the nominal ones" : "")
                       : "")
        << "\n";
  const RunOutcome o = runCampaign(cfg, opt, source, a.controller);
  if (shards == 1) return writeCampaign(cfg, o, dir, a.figures, out);
  writePartial(dir, o);
  out << "run: shard " << shard << "/" << shards << " (runs " << first << " to " << last - 1
      << ") written to " << (dir / "partial.json").string()
      << "; combine every shard with `tubempc merge`\n";
  return 0;
}

int runMerge(const MergeArgs& a, std::ostream& out) {
  std::vector<RunOutcome> parts;
  for (const std::string& s : a.shards) {
    fs::path p(s);
    std::error_code ec;
    if (fs::is_directory(p, ec)) p /= "partial.json";
    std::ifstream in(p);
    if (!in) throw InvalidInput("merge: cannot read " + p.string());
    json j;
    try {
      j = json::parse(in);
    } catch (const json::exception& e) {
      throw InvalidInput("merge: " + p.string() + " is not JSON (" + e.what() + ")");
    }
    parts.push_back(partialFromJson(j, p.string()));
  }
  const RunOutcome m = mergePartials(std::move(parts));
  const ScenarioConfig cfg = parseScenario(m.configToml, "merge: the shards' scenario");
  const fs::path dir = a.out.empty() ? fs::path("results") / cfg.scenario : fs::path(a.out);
  checkOutDir(dir);
  return writeCampaign(cfg, m, dir, a.figures, out);
}

int writeCampaign(const ScenarioConfig& cfg, const RunOutcome& o, const std::string& outDir,
                  bool figures, std::ostream& out) {
  const fs::path dir(outDir);
  const ScenarioResult& res = o.result;
  const ModelEntry& model = findModel(cfg.model.name);
  json s = runSummary(cfg, o);

  const fs::path stage = dir / ".partial";
  std::error_code ec;
  fs::remove_all(stage, ec);
  fs::create_directories(stage, ec);
  if (ec) throw InvalidInput("run: cannot create " + stage.string() + ": " + ec.message());
  try {
    std::vector<std::string> files{"summary.json", "config.toml", "report.md", "figures.py"};
    writeText(stage / "config.toml", toToml(cfg));
    writeText(stage / "figures.py", embedded::kFiguresPy);
    if (res.ce.ran) {
      writeTrajectories(stage / "trajectories_ce.csv", res.ce, false, model.nx, model.nu);
      files.emplace_back("trajectories_ce.csv");
    }
    if (res.tube.ran) {
      writeTrajectories(stage / "trajectories_tube.csv", res.tube, true, model.nx, model.nu);
      writeTubes(stage / "tubes.csv", res, model.nx);
      files.emplace_back("trajectories_tube.csv");
      files.emplace_back("tubes.csv");
    }
    writeText(stage / "summary.json", s.dump(2) + "\n");  // the figures read the model block
    std::string note;
    if (figures) {
      const auto pngs = drawFigures(stage, note);
      s["figures"] = pngs;
      files.insert(files.end(), pngs.begin(), pngs.end());
      files.emplace_back("figures.log");
    } else {
      note = "figures not drawn (--no-figures)";
    }
    if (!note.empty()) s["figures_note"] = note;
    writeText(stage / "summary.json", s.dump(2) + "\n");
    writeReport(s, stage.string());
    for (const std::string& f : files) {
      fs::rename(stage / f, dir / f, ec);
      if (ec) throw InvalidInput("run: cannot move " + f + " into " + dir.string());
    }
    fs::remove_all(stage, ec);
  } catch (...) {
    fs::remove_all(stage, ec);
    throw;
  }

  out << std::setprecision(4);
  for (const char* c : {"ce", tubeKey(cfg)}) {
    if (!s.contains(c)) continue;
    const json& j = s[c];
    const json& v = j["verdict"];
    out << c << ": ";
    if (v["headline"] != "ok") out << v["headline"].get<std::string>() << ". ";
    out << j["violating_runs"] << " of " << cfg.sim.runs << " runs crossed a state constraint (max "
        << j["max_violation"].get<double>() << ")";
    if (j.contains("softened_samples"))
      out << ", softened samples " << j["softened_samples"] << " of " << j["samples"]
          << ", relaxed QPs " << j["relaxed_qps"] << ", nominal final error "
          << j["nominal"]["final_error"].get<double>();
    if (j.contains("tube_exits"))
      out << ", tube exits " << j["tube_exits"] << " (max ratio "
          << j["max_tube_ratio"].get<double>() << "), input-bound violations "
          << j["input_bound_violations"] << ", fallbacks " << j["fallbacks"];
    out << ", final error median " << j["final_error"]["median"].get<double>() << "; RTI median "
        << j["rti_us"]["median"].get<double>() << " us\n";
  }
  if (s.contains("figures_note"))
    out << "figures: " << s["figures_note"].get<std::string>() << "\n";
  out << "report: " << (dir / "report.md").string() << " (figures and CSVs beside it)\n";
  if (!s.contains(tubeKey(cfg))) return 0;
  return s[tubeKey(cfg)]["verdict"]["status"] == "held" ? 0 : 1;
}

}  // namespace tubempc::app
