// A scenario's disturbance set W = E(q_w, Q_w) scaled to E(q_w, s Q_w) through its model's
// [model] keys that size W (keys::Key::scalesW), so that code that names no model (the scenario
// doctor, docs/doctor.md) can ask how large a W the tube controller takes.
#pragma once
#include <string>
#include <vector>

#include "tubempc/scenario/scenario.hpp"

namespace tubempc {

/// Scales W of c's model by s > 0 (semi-axes by sqrt(s)) and returns the changed keys as TOML
/// assignments ("model.w_max = 0.707"). Throws InvalidInput when s is not positive and finite
/// or the model has no key tagged scalesW.
std::vector<std::string> scaleDisturbance(ScenarioConfig& c, double s);

}  // namespace tubempc
