// The command-line subcommands, kept out of main() so that tests can call them.
#pragma once
#include <CLI/CLI.hpp>
#include <ostream>

#include "tubempc/sim/quadrotor_tube_check.hpp"

namespace tubempc::app {

struct TubeCheckArgs {
  TubeCheckScenario scenario;
  bool json = false;
};

/// Registers --runs, --seed, --bounder, --json and the tube/discretisation options.
void addTubeCheckOptions(CLI::App& cmd, TubeCheckArgs& a);

/// Runs the check and prints it (JSON with --json). Returns 0 when the tube held
/// (max ratio <= 1 + 1e-6, no input-bound violation), 1 otherwise; throws InvalidInput.
int runTubeCheck(const TubeCheckArgs& a, std::ostream& out);

}  // namespace tubempc::app
