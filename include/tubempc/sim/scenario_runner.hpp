// runScenario (sim/scenario_run.hpp) for any model and bounder: the body every model's entry
// (models/<name>/register.cpp) instantiates. Set-up allocates and throws InvalidInput; the
// closed loops run on `opt.jobs` threads, run r of both controllers with seed + r + 1.
#pragma once
#include <algorithm>
#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <thread>

#include "tubempc/core/ellipsoid.hpp"
#include "tubempc/scenario/controller_settings.hpp"
#include "tubempc/sim/scenario_run.hpp"

namespace tubempc {

namespace scenario_detail {
inline ClosedLoopOptions loopOptions(const ScenarioConfig& c, std::uint64_t seed, bool nominal,
                                     bool record, double every) {
  ClosedLoopOptions o;
  o.duration = c.sim.duration;
  o.finePeriod = c.sim.finePeriod;
  o.disturbance = nominal ? SimDisturbance::None : c.sim.disturbance;
  o.hold = c.sim.disturbanceHold;
  o.scale = c.sim.disturbanceScale;
  o.exitTol = c.sim.exitTol;
  o.seed = seed;
  o.recordEvery = record ? every : 0.0;
  o.recordTubes = record && nominal;
  o.errorWeight = c.task.Pdiag;
  if (c.sim.freezeFor > 0) {
    o.freezeFrom = c.sim.freezeFrom;
    o.freezeFor = c.sim.freezeFor;
  }
  return o;
}

// One low-level evaluation (interpolation + mu) on states inside the tube, timed in batches.
template <int NX, int NU>
Percentiles timeFeedbackLaw(const PublishedTube<NX, NU>& tube) {
  std::mt19937_64 rng(7);
  constexpr int kBatch = 1000, kBatches = 200;
  std::vector<double> ts(kBatch);
  std::vector<Vec<NX>> xs(kBatch);
  std::uniform_real_distribution<double> ut(tube.t0(), tube.tEnd());
  Vec<NX> q;
  Mat<NX, NX> Q;
  for (int i = 0; i < kBatch; ++i) {
    ts[i] = ut(rng);
    tube.tubeAt(ts[i], q, Q);
    xs[i] = sampleInside<NX>(q, ellipsoidFactor<NX>(Q), rng);
  }
  typename PublishedTube<NX, NU>::Sample scratch;
  Vec<NU> u, acc = Vec<NU>::Zero();
  std::vector<double> ns;
  for (int b = 0; b < kBatches; ++b) {
    Stopwatch sw;
    for (int i = 0; i < kBatch; ++i) {
      tube.feedback(ts[i], xs[i], u, scratch);
      acc += u;
    }
    ns.push_back(sw.us() * 1e3 / kBatch);
  }
  if (!acc.allFinite()) ns.push_back(INFINITY);  // keeps the loop from being optimised away
  return percentiles(ns);
}
}  // namespace scenario_detail

/// runScenario (sim/scenario_run.hpp) for a model and its bounder; a model's entry calls it.
template <InputAffineModel M, class Bounder>
ScenarioResult runScenarioWith(const M& m, const Bounder& bounder, const ScenarioConfig& cfg,
                               const ScenarioRunOptions& opt) {
  using namespace scenario_detail;
  using Dyn = TubeDynamics<M, Bounder>;
  constexpr int nx = M::nx, nu = M::nu;
  const VecX x0 = cfg.task.x0, xref = cfg.task.xref;
  const auto& sys = m.system();
  for (int i = 0; i < sys.X.count(); ++i)
    if (sys.X.C.col(i).dot(x0) > sys.X.c(i))
      throw InvalidInput("task.x0: the initial state violates the state constraints");
  const CeOcp<M> ceOcp(m, ceSettings(cfg, m));  // tube MPC's start guess
  const bool doCe = opt.ce && cfg.ce.enabled, doTube = opt.tube && cfg.tube.enabled;
  const CeOcp<M> ceCtrlOcp(m, doCe ? ceControllerSettings(cfg, m) : ceSettings(cfg, m));
  ScenarioResult res;
  const TubeControllerOptions topt = tubeControllerOptions(cfg);
  std::unique_ptr<TubeOcp<Dyn>> tubeOcp;
  TubeStart start;
  PublishedTube<nx, nu> initialTube;
  if (doTube) {
    tubeOcp = std::make_unique<TubeOcp<Dyn>>(Dyn(m, bounder), tubeSettings(cfg, m, bounder));
    const auto uc = ceCentreInputs(ceOcp, x0, cfg.tube.loop.N);
    TubeController<Dyn> c(*tubeOcp, tubeRtiOptions(), topt);
    // The low level starts with the certified tube of the start controls; Fig. 3 shows the
    // initial suboptimal tube (the reduced problem's), unless that is the start tube itself.
    initialTube = c.makeBuffer();
    start = c.initialise(x0, uc, &initialTube);
    PublishedTube<nx, nu> reducedTube = c.makeBuffer();
    const bool reducedOk =
        !start.usedReduced &&
        c.certify(0.0, x0, start.reduced, reducedTube).status == CertifyStatus::Ok;
    Vec<nx> q;
    Mat<nx, nx> Q;
    const PublishedTube<nx, nu>& fig3 = reducedOk ? reducedTube : initialTube;
    for (double t = 0; t <= fig3.tEnd() + 1e-12; t += opt.recordEvery) {
      fig3.tubeAt(t, q, Q);
      const Vec<nx> d = Q.diagonal();  // contiguous copy: the diagonal view is strided
      res.initialTube.push_back({0, t, std::vector<double>(q.data(), q.data() + nx),
                                 std::vector<double>(d.data(), d.data() + nx)});
    }
    res.muNs = timeFeedbackLaw(initialTube);
  }
  // Tasks: index -1 is the nominal run; controller 0 = CE, 1 = tube.
  struct Task {
    int controller, run;
  };
  std::vector<Task> tasks;
  if (opt.shards < 1 || opt.shard < 0 || opt.shard >= opt.shards)
    throw InvalidInput("run: shard " + std::to_string(opt.shard) + " of " +
                       std::to_string(opt.shards) + " does not exist");
  const auto [first, last] = shardRuns(cfg.sim.runs, opt.shard, opt.shards);
  for (int r = -1; r < cfg.sim.runs; ++r) {
    if (r < 0 ? opt.shard != 0 : (r < first || r >= last)) continue;
    if (doCe) tasks.push_back({0, r});
    if (doTube) tasks.push_back({1, r});
  }
  res.ce.ran = doCe;
  res.tube.ran = doTube;
  // Finished runs wait here until every earlier run of their controller is folded into its
  // digest: the digest is then the same for any number of workers (its sums are ordered).
  const int recorded = recordedRuns(cfg.sim.runs, opt.recordRuns);
  struct Fold {
    int next;
    std::map<int, RunResult> waiting;
  } folds[2] = {{first, {}}, {first, {}}};
  std::mutex foldMutex;
  for (ControllerResult* cr : {&res.ce, &res.tube})
    if (cr->ran) cr->recorded.resize(static_cast<std::size_t>(recorded));
  auto fold = [&](int controller, int run, RunResult&& rr) {
    std::lock_guard<std::mutex> g(foldMutex);
    Fold& f = folds[controller];
    ControllerResult& cr = controller == 0 ? res.ce : res.tube;
    f.waiting.emplace(run, std::move(rr));
    while (!f.waiting.empty() && f.waiting.begin()->first == f.next) {
      auto node = f.waiting.extract(f.waiting.begin());
      cr.digest.add(node.key(), node.mapped());
      if (node.key() < recorded)
        cr.recorded[static_cast<std::size_t>(node.key())] = std::move(node.mapped());
      ++f.next;
    }
  };
  std::atomic<int> next{0}, done{0};
  std::mutex errMutex;
  std::string error;
  auto worker = [&] {
    for (;;) {
      const int i = next++;
      if (i >= static_cast<int>(tasks.size())) return;
      const Task tk = tasks[static_cast<std::size_t>(i)];
      try {
        const bool nominal = tk.run < 0;
        const bool record = nominal || tk.run < opt.recordRuns;
        const ClosedLoopOptions lo =
            loopOptions(cfg, cfg.sim.seed + static_cast<std::uint64_t>(tk.run + 1), nominal, record,
                        opt.recordEvery);
        RunResult rr;
        if (tk.controller == 0) {
          CeController<M> c(ceCtrlOcp, ceRtiOptions(), cfg.ce.loop.iterations, cfg.ce.loop.shift);
          c.initialise(x0);
          rr = runCeLoop(c, m, x0, xref, {cfg.ce.loop.period, cfg.ce.loop.delay}, lo);
        } else {
          TubeController<Dyn> c(*tubeOcp, tubeRtiOptions(), topt);
          c.start(start);
          rr = runTubeLoop(c, initialTube, x0, xref, {cfg.tube.loop.period, cfg.tube.loop.delay},
                           lo);
        }
        if (nominal)
          (tk.controller == 0 ? res.ce : res.tube).nominal = std::move(rr);
        else
          fold(tk.controller, tk.run, std::move(rr));
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> g(errMutex);
        if (error.empty()) error = e.what();
      }
      const int d = ++done;
      if (opt.progress) opt.progress(d, static_cast<int>(tasks.size()));
    }
  };
  const int jobs = std::max(1, opt.jobs);
  std::vector<std::thread> pool;
  for (int j = 1; j < jobs; ++j) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  if (!error.empty()) throw InvalidInput(error);
  return res;
}

}  // namespace tubempc
