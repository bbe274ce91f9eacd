// The tubempc command line: parse, dispatch, print. Exit status 0 on success, 1 when a
// check fails, 2 on bad input.
#include <CLI/CLI.hpp>
#include <iostream>
#include <limits>

#include "tubempc/app/commands.hpp"
#include "tubempc/core/error.hpp"
#include "tubempc/scenario/model_registry.hpp"
#include "tubempc/scenario/resource_limits.hpp"

int main(int argc, char** argv) {
  CLI::App app{"tubempc: real-time robust nonlinear MPC with ellipsoidal tubes"};
  app.require_subcommand(1);
  auto* models = app.add_subcommand("models", "list the registered models (docs/models.md)");
  tubempc::app::TubeCheckArgs tc;
  auto* check = app.add_subcommand("tube-check", "Monte Carlo check of a model's heuristic tube");
  tubempc::app::addTubeCheckOptions(*check, tc);
  tubempc::app::BenchArgs ba;
  auto* bench = app.add_subcommand("bench", "closed-loop RTI latency of CE and tube MPC");
  // Upper limits keep every command's run time and sample memory bounded.
  bench->add_option("config", ba.config, "scenario TOML (default: the embedded quadrotor)")
      ->check(CLI::ExistingFile);
  bench->add_option("--ce-rtis", ba.ceRtis, "certainty-equivalent RTIs")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  bench->add_option("--tube-rtis", ba.tubeRtis, "tube RTIs")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  bench->add_option("--seed", ba.seed, "disturbance seed")
      ->check(CLI::Range(0LL, std::numeric_limits<long long>::max()))
      ->capture_default_str();
  bench->add_flag("--json", ba.json, "print one JSON object");
  tubempc::app::ValidateArgs va;
  auto* validate = app.add_subcommand("validate", "our SQP vs Ipopt on the same NLP");
  validate->add_option("config", va.config, "scenario TOML (default: the embedded quadrotor)")
      ->check(CLI::ExistingFile);
  validate->add_flag("--json", va.json, "print one JSON object");
  validate->add_flag("--ce-only", va.ceOnly, "skip the tube comparison");
  validate->add_option("--sqp-iterations", va.sqpIterations, "tube SQP iterations")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  validate->add_option("--ipopt-iterations", va.ipoptIterations, "Ipopt iteration limit")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  validate
      ->add_option("--settings", va.settings,
                   "paper (the quadrotor's), shipped (the scenario's), both, or all (+ the full "
                   "shipped tube problem)")
      ->check(CLI::IsMember({"paper", "shipped", "both", "all"}))
      ->capture_default_str();
  tubempc::app::RunArgs ra;
  auto* run = app.add_subcommand(
      "run", "the paper's experiment: closed-loop Monte Carlo of CE and tube MPC, report");
  run->add_option("config", ra.config, "scenario TOML (default: the embedded quadrotor)");
  run->add_option("--out", ra.out, "output directory (default: results/<scenario>)");
  run->add_option("--runs", ra.runs, "disturbed runs per controller (overrides sim.runs)")
      ->check(CLI::Range(1, tubempc::limits::kMaxRuns));
  run->add_option("--seed", ra.seed, "random seed (overrides sim.seed)")
      ->check(CLI::Range(0LL, std::numeric_limits<long long>::max()));
  run->add_option("--controller", ra.controller,
                  "ce, tube, tube-zo (the zero-order tube mode) or both")
      ->check(CLI::IsMember({"ce", "tube", "tube-zo", "both"}))
      ->capture_default_str();
  run->add_option("--jobs,-j", ra.jobs, "worker threads (default: one per core)")
      ->check(CLI::Range(1, tubempc::limits::kMaxJobs));
  run->add_option("--record-runs", ra.recordRuns,
                  "disturbed runs 0..N-1 kept in full, trajectories included (default 50); every "
                  "run is in the summary's counts and percentiles")
      ->check(CLI::Range(0, 1000000));
  bool noFigures = false, quiet = false;
  run->add_flag("--no-figures", noFigures, "do not call python3/matplotlib");
  run->add_flag("--quiet,-q", quiet, "no progress on stderr");
  run->add_option("--shard", ra.shard,
                  "I/N: run shard I of N (0 <= I < N) and write OUT/partial.json for `merge`");
  tubempc::app::MergeArgs ma;
  bool mergeNoFigures = false;
  auto* merge = app.add_subcommand(
      "merge", "combine the partial results of every shard of a campaign (run --shard I/N)");
  merge->add_option("shards", ma.shards, "each shard's output directory or partial.json")
      ->required();
  merge->add_option("--out", ma.out, "output directory (default: results/<scenario>)");
  merge->add_flag("--no-figures", mergeNoFigures, "do not call python3/matplotlib");
  tubempc::app::RealtimeArgs rt;
  auto* realtime =
      app.add_subcommand("realtime", "the two-rate controller on two threads in real time");
  realtime->add_option("config", rt.config, "scenario TOML (default: the embedded quadrotor)");
  realtime->add_option("--duration", rt.run.duration, "wall-clock seconds")->capture_default_str();
  realtime->add_flag("--json", rt.json, "print one JSON object");
  // The threads' scheduling (docs/realtime.md, "Scheduling"); what is refused is reported.
  tubempc::SchedulingRequest& sr = rt.run.scheduling;
  bool normalScheduler = false, noMlock = false;
  realtime->add_flag("--normal-scheduler", normalScheduler,
                     "do not ask for SCHED_FIFO (both threads under the normal scheduler)");
  realtime->add_option("--fast-priority", sr.fast.priority, "the fast loop's SCHED_FIFO priority")
      ->check(CLI::Range(1, 99))
      ->capture_default_str();
  realtime->add_option("--mpc-priority", sr.mpc.priority, "the MPC thread's SCHED_FIFO priority")
      ->check(CLI::Range(1, 99))
      ->capture_default_str();
  realtime->add_option("--fast-cpu", sr.fast.cpu, "the fast loop's core (-1: the last one)")
      ->check(CLI::Range(-1, 4095))
      ->capture_default_str();
  realtime
      ->add_option("--mpc-cpu", sr.mpc.cpu,
                   "the MPC thread's core (-1: the first one, when it is not the fast loop's)")
      ->check(CLI::Range(-1, 4095))
      ->capture_default_str();
  realtime->add_flag("--no-mlock", noMlock, "do not lock the process's memory");
  tubempc::app::ConfigArgs ca;
  auto* config = app.add_subcommand(
      "config", "print the scenario with every key resolved, as `run` writes config.toml");
  config->add_option("config", ca.config, "scenario TOML (default: the embedded quadrotor)");
  tubempc::app::DoctorArgs da;
  auto* doctor = app.add_subcommand(
      "doctor", "in seconds, before a campaign: will the tube controller hold, and if not why");
  doctor->add_option("config", da.config, "scenario TOML (default: the embedded quadrotor)");
  doctor->add_option("--runs", da.runs, "adversarial runs of the closed-loop check")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  doctor->add_flag("--json", da.json, "print the findings as JSON");
  tubempc::app::InvariantArgs ia;
  auto* invariant = app.add_subcommand(
      "invariant", "the robust invariant terminal set at the target (an SDP, checked)");
  invariant->add_option("config", ia.config, "scenario TOML (default: the embedded quadrotor)");
  invariant->add_option("--grid", ia.grid, "lambda and kappa values per axis of the search")
      ->check(CLI::Range(2, 50))
      ->capture_default_str();
  invariant->add_option("--starts", ia.starts, "boundary points of the simulation check")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  invariant->add_flag("--json", ia.json, "print one JSON object");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  try {
    if (models->parsed()) {
      for (const tubempc::ModelEntry* m : tubempc::registeredModels())
        std::cout << m->name << " (nx " << m->nx << ", nu " << m->nu << ", nw " << m->nw
                  << "): " << m->summary << "\n";
      return 0;
    }
    if (check->parsed()) return tubempc::app::runTubeCheck(tc, std::cout);
    if (bench->parsed()) return tubempc::app::runBench(ba, std::cout);
    if (validate->parsed()) return tubempc::app::runValidate(va, std::cout);
    if (realtime->parsed()) {
      sr.fast.realtime = sr.mpc.realtime = !normalScheduler;
      sr.lockMemory = !noMlock;
      return tubempc::app::runRealtimeCommand(rt, std::cout);
    }
    if (invariant->parsed()) return tubempc::app::runInvariant(ia, std::cout);
    if (config->parsed()) return tubempc::app::runConfig(ca, std::cout);
    if (doctor->parsed()) return tubempc::app::runDoctor(da, std::cout);
    if (run->parsed()) {
      ra.figures = !noFigures;
      ra.progress = !quiet;
      return tubempc::app::runRun(ra, std::cout, std::cerr);
    }
    if (merge->parsed()) {
      ma.figures = !mergeNoFigures;
      return tubempc::app::runMerge(ma, std::cout);
    }
  } catch (const tubempc::InvalidInput& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  } catch (const std::bad_alloc&) {
    // The inputs that size memory are checked beforehand (docs/config.md); this is the rest.
    std::cerr << "error: out of memory\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
  return 2;
}
