// The tubempc command line: parse, dispatch, print. Exit status 0 on success, 1 when a
// check fails, 2 on bad input.
#include <CLI/CLI.hpp>
#include <iostream>

#include "tubempc/app/commands.hpp"
#include "tubempc/core/error.hpp"

int main(int argc, char** argv) {
  CLI::App app{"tubempc: real-time robust nonlinear MPC with ellipsoidal tubes"};
  app.require_subcommand(1);
  tubempc::app::TubeCheckArgs tc;
  auto* check =
      app.add_subcommand("tube-check", "Monte Carlo check of the quadrotor's heuristic tube");
  tubempc::app::addTubeCheckOptions(*check, tc);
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
    if (check->parsed()) return tubempc::app::runTubeCheck(tc, std::cout);
  } catch (const tubempc::InvalidInput& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
  return 2;
}
