// `tubempc validate` for any model (docs/solver.md, "Validation"): our SQP iterated to
// convergence against Ipopt on the same discretised NLP (ipopt_ocp.hpp: the same RK4, costs
// and constraints), for certainty-equivalent and tube MPC from the task's x0. A block passes
// when both solvers succeed, their costs agree to `tol` relative and both answers satisfy the
// constraints to 1e-6. Validation code: allocates freely.
#pragma once
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "tubempc/control/tube_controller.hpp"
#include "tubempc/control/tube_init.hpp"
#include "tubempc/core/error.hpp"
#include "tubempc/core/timer.hpp"
#include "tubempc/scenario/controller_settings.hpp"
#include "tubempc/validate/ipopt_ocp.hpp"

namespace tubempc {

struct ValidationOptions {
  bool ceOnly = false;         ///< skip the (slow) tube comparison
  int sqpIterations = 300;     ///< tube SQP iterations
  int ipoptIterations = 3000;  ///< Ipopt iteration limit
  double tol = 1e-5;           ///< pass when rel_cost_diff < tol
  bool paper = true;           ///< a model's own reference settings (the quadrotor's: the paper's)
  bool shipped = true;         ///< the configured scenario's settings
  bool full = false;           ///< also the shipped tube problem with free gains
};

/// One comparison of our SQP with Ipopt.
struct ValidationBlock {
  std::string name;
  double relCostDiff = INFINITY, maxPrimalDiff = INFINITY;
  std::string ipoptStatus;
  int ipoptIterations = 0;
  double ipoptCost = NAN, ipoptViolation = INFINITY, ipoptSeconds = 0;
  std::string sqpStatus;
  int sqpIterations = 0;
  bool sqpConverged = false;
  double sqpLastStepNorm = NAN, sqpCost = NAN, sqpViolation = INFINITY, sqpSeconds = 0;
  OcpDims dims;
  std::string gains;              ///< tube blocks: "frozen" or "free"
  double terminalMinSlack = NAN;  ///< tube blocks with terminal rows: min hi - h at the answer
  bool pass = false;
};

struct ValidationReport {
  std::string model;
  std::vector<ValidationBlock> blocks;
  bool pass() const {
    return !blocks.empty() &&
           std::all_of(blocks.begin(), blocks.end(), [](const auto& b) { return b.pass; });
  }
};

/// Our SQP from uStart, then Ipopt from uStart, on the NLP of `ocp`.
template <class Ocp>
ValidationBlock compareWithIpopt(std::string name, const Ocp& ocp, RtiSolver<Ocp>& rti,
                                 const VecX& x0, const std::vector<VecX>& uStart, int sqpIter,
                                 const IpoptOptions& io, double tol) {
  ValidationBlock b;
  b.name = std::move(name);
  Stopwatch sw;
  rti.setControls(x0, uStart);
  const RtiStatus st = rti.sqp(x0, sqpIter);
  b.sqpLastStepNorm = rti.info().stepNorm;
  rti.prepare();
  b.sqpCost = rti.info().cost;
  b.sqpViolation = rti.info().violation;
  b.sqpSeconds = sw.us() * 1e-6;
  b.sqpStatus = to_string(st);
  b.sqpIterations = rti.iterations();
  b.sqpConverged = rti.iterations() < sqpIter;
  const IpoptResult ip = solveWithIpopt(ocp, x0, uStart, io);
  b.maxPrimalDiff = 0;
  for (std::size_t k = 0; k < ip.u.size(); ++k)
    b.maxPrimalDiff =
        std::max(b.maxPrimalDiff, (ip.u[k] - rti.controls()[k]).cwiseAbs().maxCoeff());
  b.relCostDiff = std::abs(b.sqpCost - ip.cost) / std::max(1.0, std::abs(ip.cost));
  b.ipoptStatus = ip.status;
  b.ipoptIterations = ip.iterations;
  b.ipoptCost = ip.cost;
  b.ipoptViolation = ip.maxConstraintViolation;
  b.ipoptSeconds = ip.seconds;
  b.dims = ocp.dims();
  constexpr double kFeasible = 1e-6;  // both answers must satisfy the constraints
  b.pass = ip.ok && st == RtiStatus::Ok && b.relCostDiff < tol && b.sqpViolation < kFeasible &&
           b.ipoptViolation < kFeasible;
  return b;
}

/// Smallest slack hi - h of the terminal rows at U (infinity without terminal rows).
template <class Ocp>
double terminalSlack(const Ocp& ocp, const VecX& x0, const std::vector<VecX>& u) {
  const int nhT = ocp.dims().nhT;
  ShootingNlp nlp(makeProblemView(ocp), x0);
  VecX g, glo, ghi;
  if (nhT == 0 || !nlp.evaluate(ShootingNlp::stack(u), nullptr, nullptr, &g, nullptr, &glo, &ghi))
    return INFINITY;
  return (ghi.tail(nhT) - g.tail(nhT)).minCoeff();
}

/// Certainty-equivalent MPC from x0, started at the settings' reference input.
template <InputAffineModel M>
ValidationBlock validateCe(std::string name, const M& m, const CeOcpSettings& s, const VecX& x0,
                           const IpoptOptions& io, double tol) {
  const CeOcp<M> ce(m, s);
  RtiSolver<CeOcp<M>> rti(ce);
  return compareWithIpopt(std::move(name), ce, rti, x0,
                          std::vector<VecX>(static_cast<std::size_t>(s.N), s.uref), 100, io, tol);
}

/// The tube NLP from the start of method section 4 (initialiseTube's reduced solution). With
/// frozenGains, lambda, kappa and K stay at the heuristic tube's values (the reduced problem:
/// only the centre inputs u_x move), from the heuristic controls.
template <InputAffineModel M, class Bounder>
ValidationBlock validateTube(std::string name, const M& m, const Bounder& bounder,
                             const CeOcpSettings& ceS, const TubeOcpSettings& s, const VecX& x0,
                             const RtiOptions& sqp, bool frozenGains, int sqpIterations,
                             const IpoptOptions& io, double tol) {
  using Dyn = TubeDynamics<M, Bounder>;
  const CeOcp<M> ce(m, ceS);
  TubeOcp<Dyn> ocp(Dyn(m, bounder), s);
  const auto uc = ceCentreInputs(ce, x0, s.N);
  const auto init = initialiseTube(ocp, x0, uc, sqp, 30);
  if (init.status != TubeInitStatus::Ok)
    throw InvalidInput(std::string("validate: tube initialisation failed: ") + init.detail);
  ocp.freezeToReferences(frozenGains);
  RtiSolver<TubeOcp<Dyn>> rti(ocp, sqp);
  ValidationBlock b =
      compareWithIpopt(std::move(name), ocp, rti, x0, frozenGains ? init.heuristic : init.reduced,
                       sqpIterations, io, tol);
  b.gains = frozenGains ? "frozen" : "free";
  if (ocp.dims().nhT > 0) b.terminalMinSlack = terminalSlack(ocp, x0, rti.controls());
  return b;
}

/// The configured scenario's blocks: ce_shipped, tube_shipped (gains frozen, docs/solver.md
/// says why) and, with opt.full, tube_shipped_full (free gains, the controller's start SQP).
template <InputAffineModel M, class Bounder>
void validateShipped(const ScenarioConfig& cfg, const M& m, const Bounder& b,
                     const ValidationOptions& opt, ValidationReport& out) {
  IpoptOptions io;
  io.maxIter = opt.ipoptIterations;
  out.model = cfg.model.name;
  const CeOcpSettings ce = ceSettings(cfg, m);
  out.blocks.push_back(validateCe("ce_shipped", m, ce, cfg.task.x0, io, opt.tol));
  if (opt.ceOnly) return;
  const TubeOcpSettings tube = tubeSettings(cfg, m, b);
  out.blocks.push_back(validateTube("tube_shipped", m, b, ce, tube, cfg.task.x0, tubeSqpOptions(),
                                    true, opt.sqpIterations, io, opt.tol));
  if (opt.full)
    out.blocks.push_back(validateTube("tube_shipped_full", m, b, ce, tube, cfg.task.x0,
                                      tubeStartSqpOptions(), false, opt.sqpIterations,
                                      stalledObjectiveAcceptance(io), opt.tol));
}

}  // namespace tubempc
