// LqrTubeCheck::validate (sim/lqr_tube_check.hpp): the options of `tubempc tube-check`.
#include "tubempc/sim/lqr_tube_check.hpp"

#include <cmath>

#include "tubempc/core/error.hpp"

namespace tubempc {

void LqrTubeCheck::validate() const {
  auto positive = [](double v, const char* name) {
    if (!(std::isfinite(v) && v > 0.0))
      throw InvalidInput(std::string(name) + " must be a positive number");
  };
  positive(horizon, "horizon");
  positive(eps, "eps");
  positive(check.fineStep, "fine-step");
  positive(check.disturbanceHold, "disturbance-hold");
  if (!(check.disturbanceScale >= 0.0 && std::isfinite(check.disturbanceScale)))
    throw InvalidInput("disturbance-scale must be a non-negative number");
  if (intervals < 1) throw InvalidInput("intervals must be >= 1");
  if (steps < 1) throw InvalidInput("steps must be >= 1");
  if (check.runs < 1) throw InvalidInput("runs must be >= 1");
  if (check.jobs < 1) throw InvalidInput("jobs must be >= 1");
  if (!(centreMargin >= 0.0 && centreMargin < 1.0))
    throw InvalidInput("centre-margin must be in [0, 1)");
  if (check.fineStep > horizon / intervals)
    throw InvalidInput("fine-step must not exceed the hold interval");
  // Bounds on what sizes loops and memory (as for `tubempc run`, docs/config.md).
  if (check.disturbanceHold < check.fineStep)
    throw InvalidInput("disturbance-hold must be >= fine-step");
  if (intervals > 1000 || steps > 1000) throw InvalidInput("intervals and steps must be <= 1000");
  if (!(horizon / check.fineStep <= 1e8)) throw InvalidInput("horizon / fine-step must be <= 1e8");
  if (check.runs > 1000000 || check.jobs > 256)
    throw InvalidInput("runs must be <= 1000000 and jobs <= 256");
}

}  // namespace tubempc
