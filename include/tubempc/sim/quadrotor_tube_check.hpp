// The `tubempc tube-check` experiment for the quadrotor: the heuristic tube of method
// section 4 along a clipped LQR centre path from x0 toward x_ref, checked by Monte Carlo.
#pragma once
#include <string>
#include <vector>

#include "tubempc/sim/lqr_tube_check.hpp"

namespace tubempc {

/// The quadrotor's tube check: LqrTubeCheck with the bounder chosen by name.
struct TubeCheckScenario : LqrTubeCheck {
  std::string bounder = "trace";  ///< volume | trace | printed (the paper's, not rigorous)

  /// Throws InvalidInput naming the offending field.
  void validate() const;
};

TubeCheckReport runQuadrotorTubeCheck(const TubeCheckScenario& s);

}  // namespace tubempc
