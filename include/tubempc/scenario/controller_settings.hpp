// From a ScenarioConfig to the settings of both controllers, for any model and bounder.
// Set-up code: allocates, throws InvalidInput (terminal ingredients failing, no invariant set).
#pragma once
#include <cmath>
#include <string>

#include "tubempc/control/tube_controller.hpp"
#include "tubempc/model/equilibrium.hpp"
#include "tubempc/ocp/ce_ocp.hpp"
#include "tubempc/ocp/terminal_ingredients.hpp"
#include "tubempc/ocp/tube_ocp.hpp"
#include "tubempc/rti/rti_options.hpp"
#include "tubempc/scenario/scenario.hpp"
#include "tubempc/scenario/stored_invariant_set.hpp"
#include "tubempc/tube/invariant_set.hpp"

namespace tubempc {

/// RTI options for the tube OCP: roll the nodes out (every node's Q positive definite,
/// method 8.1), a merit line search, and the relaxed QP when the linearisation is infeasible.
RtiOptions tubeRtiOptions();

/// RTI options for certainty-equivalent MPC: the relaxed QP when it is infeasible (with hard
/// constraints past a state constraint every QP is; soft ones keep it feasible), so that the
/// controller keeps steering instead of replaying old plans.
RtiOptions ceRtiOptions();

/// The high level's options of [tube]: iterations, shift, certification grid, backup tail.
TubeControllerOptions tubeControllerOptions(const ScenarioConfig& c);

namespace detail {
// The fields both OCP settings share: discretisation, task, input weight (u - u_ref).
template <class S, InputAffineModel M>
S loopSettings(const LoopConfig& l, const ScenarioConfig& c, const M& m) {
  S s;
  s.N = l.N;
  s.steps = l.steps;
  s.dt = l.dt;
  s.xref = c.task.xref;
  s.uref = equilibriumInput(m, Vec<M::nx>(c.task.xref));
  s.Pdiag = c.task.Pdiag;
  s.Rdiag = l.Rdiag;
  return s;
}

// The LQR cost-to-go at (xref, uref) of [tube]'s weights (both controllers' terminal cost).
template <InputAffineModel M>
MatXX lqrWeight(const ScenarioConfig& c, const M& m, const VecX& uref) {
  const TubeConfig& t = c.tube;
  const MatXX Q =
      MatXX(c.task.Pdiag.asDiagonal()) + t.lqrStateWeight * MatXX::Identity(M::nx, M::nx);
  const MatXX R = t.lqrInputWeight * MatXX::Identity(M::nu, M::nu);
  return lqrTerminalWeight(m, c.task.xref, uref, Q, R);
}
}  // namespace detail

/// Certainty-equivalent OCP settings of [ce] and [task] with hard constraints and no terminal
/// cost: the OCP of tube MPC's start guess (ceCentreInputs needs nu controls per interval).
template <InputAffineModel M>
CeOcpSettings ceSettings(const ScenarioConfig& c, const M& m) {
  return detail::loopSettings<CeOcpSettings>(c.ce.loop, c, m);
}

/// The certainty-equivalent controller's OCP: ceSettings plus ce.soft_weight (soft state
/// constraints) and, with ce.terminal_lqr, the LQR cost-to-go of tube MPC.
template <InputAffineModel M>
CeOcpSettings ceControllerSettings(const ScenarioConfig& c, const M& m) {
  CeOcpSettings s = ceSettings(c, m);
  s.softWeight = c.ce.softWeight;
  if (c.ce.terminalLqr) s.PT = detail::lqrWeight(c, m, s.uref);
  return s;
}

/// The robust invariant set at task.xref (docs/invariant.md) with [tube]'s lambda and kappa
/// ranges, input back-off and terminal_set_size; `grid` x `grid` (lambda, kappa) per radius.
template <InputAffineModel M, class Bounder>
InvariantSet<M::nx, M::nu> invariantSet(const ScenarioConfig& c, const M& m, const Bounder& b,
                                        int grid = 3) {
  InvariantSetOptions o;
  o.lambdaMin = c.tube.lambdaMin;
  o.lambdaMax = c.tube.lambdaMax;
  o.kappaMin = c.tube.kappaMin;
  o.kappaMax = c.tube.kappaMax;
  o.inputBackoff = c.tube.inputBackoff;
  o.grid = grid;
  o.radii.clear();
  for (double f : {0.1, 0.25, 0.5, 1.0}) o.radii.push_back(f * c.tube.terminalSetRadius);
  o.radiusScale = c.tube.terminalSetRadiusScale;
  o.objective = c.tube.terminalSetSize == TerminalSetSize::Smallest ? InvariantObjective::Smallest
                                                                    : InvariantObjective::Largest;
  return computeInvariantSet(m, b, Vec<M::nx>(c.task.xref), o);
}

/// The set the controller uses: the model's stored set where it verifies for this scenario
/// (shippedSetFor), else invariantSet's search.
template <InputAffineModel M, class Bounder>
InvariantSet<M::nx, M::nu> terminalInvariantSet(const ScenarioConfig& c, const M& m,
                                                const Bounder& b) {
  std::string why;
  InvariantSet<M::nx, M::nu> set = shippedSetFor(c, m, b, why);
  return set.status == InvariantStatus::Ok ? set : invariantSet(c, m, b);
}

/// Tube OCP settings of [tube] and [task], with the terminal ingredients it enables (the LQR
/// cost-to-go P_T, the braking backup tail, containment in the invariant set).
template <InputAffineModel M, class Bounder>
TubeOcpSettings tubeSettings(const ScenarioConfig& c, const M& m, const Bounder& b) {
  const TubeConfig& t = c.tube;
  TubeOcpSettings s = detail::loopSettings<TubeOcpSettings>(t.loop, c, m);
  s.eps = t.eps;
  s.wLambdaKappa = t.wLambdaKappa;
  s.wK = t.wK;
  s.lambdaMin = t.lambdaMin;
  s.lambdaMax = t.lambdaMax;
  s.kappaMin = t.kappaMin;
  s.kappaMax = t.kappaMax;
  s.Kmax = t.Kmax;
  s.Kstep = t.Kstep;
  s.inputBackoff = t.inputBackoff;
  s.stateBackoff = t.stateBackoff;
  if (t.terminalLqr) s.PT = detail::lqrWeight(c, m, s.uref);
  if (t.braking.enabled)
    s.tail = brakingTail(m, c.task.xref, s.uref, t.braking.input, t.braking.horizon,
                         t.braking.points, t.braking.margin);
  if (t.terminalSet != TerminalSetUse::None) {
    const InvariantSet<M::nx, M::nu> set = terminalInvariantSet(c, m, b);
    if (set.status != InvariantStatus::Ok)
      throw InvalidInput(std::string("tube.terminal_set: ") + to_string(set.status) +
                         (t.terminalSet == TerminalSetUse::Backup
                              ? " (tube.terminal_set = \"none\" runs without the set)"
                              : ""));
    using Mode = TubeOcpSettings::TerminalSet::Mode;
    s.terminalSet.mode = t.terminalSet == TerminalSetUse::Hard   ? Mode::Hard
                         : t.terminalSet == TerminalSetUse::Soft ? Mode::Soft
                                                                 : Mode::Backup;
    s.terminalSet.centre = set.xref;
    s.terminalSet.shape = set.Q;
    s.terminalSet.weight = t.terminalSetWeight;
    s.terminalSet.input = set.uref;
    s.terminalSet.gain = set.K;
  }
  return s;
}

}  // namespace tubempc
