// The command-line subcommands, kept out of main() so that tests can call them.
#pragma once
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "tubempc/sim/lqr_tube_check.hpp"
#include "tubempc/sim/realtime_run.hpp"

namespace tubempc {
struct InvariantReport;
struct ScenarioConfig;
}  // namespace tubempc

namespace tubempc::app {

struct TubeCheckArgs {
  std::string config;         ///< TOML file; empty: the embedded default scenario
  std::string bounder;        ///< the tube.bounder to use, one the model has; empty: the config's
  LqrTubeCheck scenario;      ///< the command's own flags (docs/tutorial.md, step 4)
  std::optional<double> eps;  ///< Q(0) = eps I; unset: the scenario's tube.eps
  bool json = false;
};

/// Registers --runs, --seed, --bounder, --json and the tube/discretisation options.
void addTubeCheckOptions(CLI::App& cmd, TubeCheckArgs& a);

/// The check `tube-check CONFIG` runs without flags: the command's own horizon, intervals and
/// fine grid, and the start tube's size tube.eps of the scenario `c`.
LqrTubeCheck tubeCheckDefaults(const ScenarioConfig& c);

/// Runs the check and prints it (JSON with --json). Returns 0 when the tube held
/// (max ratio <= 1 + 1e-6, no input-bound violation), 1 otherwise; throws InvalidInput.
int runTubeCheck(const TubeCheckArgs& a, std::ostream& out);

/// What `tube-check --json` prints for a report of the check `s`; "held" says whether the tube
/// held ({"error": status, "held": false} when the heuristic tube failed).
nlohmann::json tubeCheckJson(const TubeCheckReport& rep, const LqrTubeCheck& s);

/// A failed search in one line: the status, how its candidates failed, and the key to change
/// (docs/invariant.md, "When no set is found").
std::string invariantFailure(const InvariantReport& set);

struct BenchArgs {
  std::string config;  ///< TOML file; empty: the embedded default scenario
  int ceRtis = 1000;   ///< certainty-equivalent RTIs in the closed loop
  int tubeRtis = 200;  ///< tube RTIs in the closed loop
  std::uint64_t seed = 1;
  bool json = false;
};

/// Closed-loop RTI latency of both controllers (median, p99, max; Table II split).
int runBench(const BenchArgs& a, std::ostream& out);

struct ValidateArgs {
  std::string config;  ///< TOML file; empty: the embedded default scenario
  bool json = false;
  bool ceOnly = false;            ///< skip the (slow) tube comparison
  int sqpIterations = 300;        ///< tube SQP iterations
  int ipoptIterations = 3000;     ///< Ipopt iteration limit
  double tol = 1e-5;              ///< pass when rel_cost_diff < tol for both
  std::string settings = "both";  ///< paper, shipped (the default scenario), both, all (+ full)
};

/// Our SQP to convergence vs Ipopt on the same NLP. 0 when both agree, 1 when not.
int runValidate(const ValidateArgs& a, std::ostream& out);

struct RunArgs {
  std::string config;               ///< TOML file; empty: the embedded default scenario
  std::string out;                  ///< output directory; empty: results/<scenario>
  int runs = -1;                    ///< >= 0 overrides sim.runs
  long long seed = -1;              ///< >= 0 overrides sim.seed
  std::string controller = "both";  ///< ce | tube | tube-zo (zero-order tube mode) | both
  int jobs = 0;                     ///< worker threads; 0: one per core
  int recordRuns = -1;              ///< >= 0: disturbed runs kept in full (default 50)
  bool figures = true;              ///< call scripts/figures.py (embedded) for the PNGs
  bool progress = true;             ///< progress on `err`
  /// "I/N": run shard I of N of the campaign and write DIR/partial.json only (docs/run.md,
  /// "Campaigns on many machines"); empty: the whole campaign.
  std::string shard;
};

/// The paper's experiment for a scenario: closed-loop Monte Carlo of both controllers, then
/// summary.json, trajectory CSVs, figures and report.md in the output directory (written only
/// once every run has finished). Prints a short outcome on `out`. Returns 0 when the tube
/// controller (if it ran) kept its guarantees on every run (no constraint crossing, no tube
/// exit, no input-bound violation), 1 otherwise; throws InvalidInput on bad input.
int runRun(const RunArgs& a, std::ostream& out, std::ostream& err);

struct MergeArgs {
  std::vector<std::string> shards;  ///< each a shard's output directory or its partial.json
  std::string out;                  ///< output directory; empty: results/<scenario>
  bool figures = true;
};

/// Combines the partial results of every shard of one campaign into the outputs `run` writes
/// for the unsplit campaign (the same summary, p99 figures included, CSVs and report).
/// Returns as runRun; throws InvalidInput for a missing, repeated or foreign shard.
int runMerge(const MergeArgs& a, std::ostream& out);

struct RealtimeArgs {
  std::string config;  ///< TOML file; empty: the embedded default scenario
  RealtimeRun run;     ///< duration and the threads' scheduling
  bool json = false;
};

/// The two-rate controller on two threads in real time with a simulated plant: fast-loop
/// rate and jitter, MPC latency, hand-overs. Returns 0; throws InvalidInput on bad input.
int runRealtimeCommand(const RealtimeArgs& a, std::ostream& out);

struct ConfigArgs {
  std::string config;  ///< TOML file; empty: the embedded default scenario
};

/// Prints the scenario with every key and its value, the config.toml `run` writes (toToml):
/// parsing the text gives the same scenario. Returns 0; throws InvalidInput on bad input.
int runConfig(const ConfigArgs& a, std::ostream& out);

struct DoctorArgs {
  std::string config;  ///< TOML file; empty: the embedded default scenario
  int runs = 2;        ///< adversarial runs of the closed-loop check
  bool json = false;
};

/// The scenario doctor (docs/doctor.md): the start tube's room, the largest W, the invariant
/// set, the latency against tube.delay, a few adversarial runs. 0 when no failure is predicted,
/// 1 when one is; throws InvalidInput on bad input.
int runDoctor(const DoctorArgs& a, std::ostream& out);

struct InvariantArgs {
  std::string config;  ///< TOML file; empty: the embedded default scenario
  int grid = 3;        ///< log-spaced lambda and kappa values (grid x grid LMIs per radius)
  int starts = 40;     ///< boundary points of the simulation check
  bool json = false;
};

/// The robust invariant set E(x_ref, Q_ref) of the scenario's target (docs/invariant.md):
/// an SDP search, a double-precision check of Phi and the bounds, and a simulation from its
/// boundary under adversarial disturbances. 0 when all hold, 1 otherwise; throws InvalidInput.
int runInvariant(const InvariantArgs& a, std::ostream& out);

/// What `invariant --json` prints for the set of `cfg`; "held" says whether it is invariant
/// ({"error": status, "lmis": n, "held": false} when the search found none).
nlohmann::json invariantJson(const ScenarioConfig& cfg, const InvariantReport& set);

}  // namespace tubempc::app
