// Scenario checks that need the model itself, shared by the models' entries
// (models/<name>/register.cpp, ModelEntry::check).
#pragma once
#include <string>

#include "tubempc/model/derivatives.hpp"
#include "tubempc/model/equilibrium.hpp"
#include "tubempc/scenario/key_table.hpp"

namespace tubempc {

/// The terminal ingredients linearise at (task.xref, u_ref): with tube.terminal_lqr,
/// ce.terminal_lqr or tube.braking.enabled, xref must be a steady state for some input.
template <InputAffineModel M>
void checkTaskEquilibrium(const M& m, const ScenarioConfig& c, const std::string& source) {
  if (!(c.tube.terminalLqr || c.ce.terminalLqr || c.tube.braking.enabled)) return;
  const Vec<M::nx> xref(c.task.xref);
  const Vec<M::nu> u = equilibriumInput(m, xref);
  Vec<M::nx> xd;
  evalRhs(m, xref, u, m.system().W.q, xd);
  Eigen::Index i = 0;
  xd.cwiseAbs().maxCoeff(&i);
  if (!(xd.norm() <= 1e-9 * (1.0 + c.task.xref.norm())))
    keys::fail(source, "task.xref",
               "not an equilibrium of the model, which tube.terminal_lqr, ce.terminal_lqr and "
               "tube.braking.enabled linearise at: x' = f(xref, q_w) + G u_ref has entry " +
                   std::to_string(i) + " = " + keys::fmt(xd(i)) +
                   " for the best input u_ref; choose a steady state, or disable all three");
}

}  // namespace tubempc
