// The `tubempc tube-check` experiment for the quadrotor: the heuristic tube of method
// section 4 along a clipped LQR centre path from x0 toward x_ref, checked by Monte Carlo.
#pragma once
#include <string>
#include <vector>

#include "tubempc/sim/tube_check.hpp"
#include "tubempc/tube/heuristic_tube.hpp"

namespace tubempc {

struct TubeCheckScenario {
  std::string bounder = "trace";  ///< volume | trace | printed (the paper's, not rigorous)
  double horizon = 0.6;           ///< tube horizon [s]
  int intervals = 3;              ///< hold intervals (piecewise-constant tube controls)
  int steps = 3;                  ///< RK4 steps per interval for the heuristic's tube
  double eps = 1e-4;              ///< Q(0) = eps I
  double centreMargin = 0.5;      ///< centre input kept this fraction of each half-range inside U
  HeuristicOptions heuristic;
  TubeCheckOptions check;

  /// Throws InvalidInput naming the offending field.
  void validate() const;
};

struct TubeCheckReport {
  std::string bounder;
  HeuristicStatus status = HeuristicStatus::Ok;
  std::vector<HeuristicInterval> intervals;
  std::vector<std::vector<double>> centreInputs;  ///< u_x per interval
  TubeCheckResult result;
  double seconds = 0;  ///< wall time of the Monte Carlo
};

TubeCheckReport runQuadrotorTubeCheck(const TubeCheckScenario& s);

}  // namespace tubempc
