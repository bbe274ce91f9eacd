// From a ScenarioConfig to the quadrotor model and the settings of its two controllers.
// Set-up code: allocates, throws InvalidInput (unknown model, terminal ingredients failing).
#pragma once
#include "tubempc/config/scenario.hpp"
#include "tubempc/control/tube_controller.hpp"
#include "tubempc/model/quadrotor.hpp"
#include "tubempc/ocp/ce_ocp.hpp"
#include "tubempc/ocp/tube_ocp.hpp"
#include "tubempc/rti/rti_options.hpp"
#include "tubempc/tube/invariant_set.hpp"

namespace tubempc {

/// The Table I parameters of [model]; throws for a model name other than "quadrotor".
QuadrotorParams quadrotorParams(const ModelConfig& c);

/// Certainty-equivalent OCP settings of [ce] and [task] with hard constraints and no terminal
/// cost: the OCP of tube MPC's start guess (ceCentreInputs needs nu controls per interval).
CeOcpSettings ceSettings(const ScenarioConfig& c, const Quadrotor& m);

/// The certainty-equivalent controller's OCP: ceSettings plus ce.soft_weight (soft state
/// constraints) and, with ce.terminal_lqr, the hover LQR cost-to-go of tube MPC.
CeOcpSettings ceControllerSettings(const ScenarioConfig& c, const Quadrotor& m);

/// Tube OCP settings of [tube] and [task], with the terminal ingredients it enables (the hover
/// LQR cost-to-go P_T, the braking backup tail).
TubeOcpSettings tubeSettings(const ScenarioConfig& c, const Quadrotor& m);

/// The robust invariant set at task.xref (docs/invariant.md) with [tube]'s bounder, lambda and
/// kappa ranges and input back-off; `grid` x `grid` (lambda, kappa) per radius.
InvariantSet<10, 3> invariantSet(const ScenarioConfig& c, const Quadrotor& m, int grid = 7);

/// RTI options for the tube OCP: roll the nodes out (every node's Q positive definite,
/// method 8.1), a merit line search, and the relaxed QP when the linearisation is infeasible.
RtiOptions tubeRtiOptions();

/// RTI options for certainty-equivalent MPC: the relaxed QP when it is infeasible (with hard
/// constraints past the wall every QP is; soft ones keep it feasible), so that the controller
/// keeps steering instead of replaying old plans.
RtiOptions ceRtiOptions();

/// The high level's options of [tube]: iterations, shift, certification grid.
TubeControllerOptions tubeControllerOptions(const ScenarioConfig& c);

}  // namespace tubempc
