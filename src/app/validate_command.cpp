// `tubempc validate`: our SQP iterated to convergence against Ipopt on the same discretised
// NLP (same RK4, costs, constraints), for certainty-equivalent and tube MPC from the task's
// x0, with two sets of settings: the paper's (models/quadrotor/settings.hpp: 3 RK4 steps, no
// terminal ingredients) and the shipped ones of the default scenario (examples/quadrotor.toml:
// 6 RK4 steps, the LQR terminal cost and the braking-tail terminal rows; the tube problem
// with its feedback gains frozen, docs/solver.md says why).
#include <iomanip>
#include <nlohmann/json.hpp>

#include "quadrotor/bounder.hpp"
#include "quadrotor/from_config.hpp"
#include "quadrotor/instances.hpp"  // the shared instances
#include "quadrotor/settings.hpp"
#include "tubempc/app/commands.hpp"
#include "tubempc/config/load_scenario.hpp"
#include "tubempc/control/tube_controller.hpp"
#include "tubempc/control/tube_init.hpp"
#include "tubempc/core/timer.hpp"
#include "tubempc/validate/ipopt_ocp.hpp"

namespace tubempc::app {

namespace {
using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;

template <class Ocp>
nlohmann::json compare(const Ocp& ocp, RtiSolver<Ocp>& rti, const VecX& x0,
                       const std::vector<VecX>& uStart, int sqpIter, const IpoptOptions& io,
                       double tol, bool& pass) {
  Stopwatch sw;
  rti.setControls(x0, uStart);
  const RtiStatus st = rti.sqp(x0, sqpIter);
  const double lastStep = rti.info().stepNorm;
  rti.prepare();
  const double ours = rti.info().cost, oursViol = rti.info().violation;
  const double tOurs = sw.us() * 1e-6;
  const IpoptResult ip = solveWithIpopt(ocp, x0, uStart, io);
  double dmax = 0;
  for (std::size_t k = 0; k < ip.u.size(); ++k)
    dmax = std::max(dmax, (ip.u[k] - rti.controls()[k]).cwiseAbs().maxCoeff());
  const double rel = std::abs(ours - ip.cost) / std::max(1.0, std::abs(ip.cost));
  constexpr double kFeasible = 1e-6;  // both answers must satisfy the constraints
  pass = pass && ip.ok && st == RtiStatus::Ok && rel < tol && oursViol < kFeasible &&
         ip.maxConstraintViolation < kFeasible;
  const OcpDims& d = ocp.dims();
  return {{"rel_cost_diff", rel},
          {"max_primal_diff", dmax},
          {"ipopt_status", ip.status},
          {"ipopt_iterations", ip.iterations},
          {"ipopt_cost", ip.cost},
          {"ipopt_violation", ip.maxConstraintViolation},
          {"ipopt_seconds", ip.seconds},
          {"sqp_status", to_string(st)},
          {"sqp_iterations", rti.iterations()},
          {"sqp_converged", rti.iterations() < sqpIter},
          {"sqp_last_step_norm", lastStep},
          {"sqp_cost", ours},
          {"sqp_violation", oursViol},
          {"sqp_seconds", tOurs},
          {"problem",
           {{"N", d.N},
            {"steps", d.steps},
            {"terminal_residuals", d.nrT},
            {"terminal_constraints", d.nhT}}}};
}

// One set of settings: the model, the bounder form and both OCPs' settings.
struct Settings {
  QuadrotorParams params;
  std::string bounder;
  CeOcpSettings ce;
  TubeOcpSettings tube;
  VecX x0;
};

Settings paperSettings() {
  Settings s;
  const Quadrotor m(s.params);
  const QuadrotorTask task;
  s.bounder = "trace";
  s.ce = quadrotorCeSettings(m, task);
  s.tube = quadrotorTubeSettings(m, task);
  s.x0 = task.x0;
  return s;
}

Settings shippedSettings() {
  const ScenarioConfig cfg = defaultScenario();
  Settings s;
  s.params = quadrotorParams(cfg.model);
  const Quadrotor m(s.params);
  s.bounder = cfg.tube.bounder;
  s.ce = ceSettings(cfg, m);
  s.tube = tubeSettings(cfg, m);
  s.x0 = cfg.task.x0;
  return s;
}

// Smallest slack hi - h of the terminal rows at U (infinity without terminal rows).
template <class Ocp>
double terminalSlack(const Ocp& ocp, const VecX& x0, const std::vector<VecX>& u) {
  const int nhT = ocp.dims().nhT;
  ShootingNlp nlp(makeProblemView(ocp), x0);
  VecX g, glo, ghi;
  if (nhT == 0 || !nlp.evaluate(ShootingNlp::stack(u), nullptr, nullptr, &g, nullptr, &glo, &ghi))
    return INFINITY;
  return (ghi.tail(nhT) - g.tail(nhT)).minCoeff();
}

nlohmann::json ceBlock(const Settings& s, const IpoptOptions& io, double tol, bool& pass) {
  const Quadrotor m(s.params);
  const CeOcp<Quadrotor> ce(m, s.ce);
  RtiSolver<CeOcp<Quadrotor>> rti(ce);
  return compare(ce, rti, s.x0, std::vector<VecX>(s.ce.N, VecX(m.hoverInput())), 100, io, tol,
                 pass);
}

// The tube NLP from the start of method section 4 (initialiseTube's reduced solution). With
// frozenGains, lambda, kappa and K stay at the heuristic tube's values (the reduced problem:
// only the centre inputs u_x move), from the heuristic controls.
nlohmann::json tubeBlock(const Settings& s, const RtiOptions& sqp, bool frozenGains,
                         int sqpIterations, const IpoptOptions& io, double tol, bool& pass) {
  const Quadrotor m(s.params);
  const CeOcp<Quadrotor> ce(m, s.ce);
  const QuadrotorBounder b(m, QuadrotorBounder::parseForm(s.bounder));
  TubeOcp<Dyn> ocp(Dyn(m, b), s.tube);
  const auto uc = ceCentreInputs(ce, s.x0, s.tube.N);
  const auto init = initialiseTube(ocp, s.x0, uc, sqp, 30);
  if (init.status != TubeInitStatus::Ok)
    throw InvalidInput(std::string("validate: tube initialisation failed: ") + init.detail);
  ocp.freezeToReferences(frozenGains);
  RtiSolver<TubeOcp<Dyn>> rti(ocp, sqp);
  nlohmann::json j = compare(ocp, rti, s.x0, frozenGains ? init.heuristic : init.reduced,
                             sqpIterations, io, tol, pass);
  j["gains"] = frozenGains ? "frozen" : "free";
  if (ocp.dims().nhT > 0) j["terminal_min_slack"] = terminalSlack(ocp, s.x0, rti.controls());
  return j;
}
}  // namespace

int runValidate(const ValidateArgs& a, std::ostream& out) {
  if (a.settings != "paper" && a.settings != "shipped" && a.settings != "both" &&
      a.settings != "all")
    throw InvalidInput("validate: --settings must be paper, shipped, both or all");
  bool pass = true;
  IpoptOptions io;
  io.maxIter = a.ipoptIterations;
  nlohmann::json j;
  const bool paper = a.settings != "shipped", shipped = a.settings != "paper";
  if (paper) {
    const Settings s = paperSettings();
    j["ce"] = ceBlock(s, io, a.tol, pass);
    if (!a.ceOnly)
      j["tube"] = tubeBlock(s, tubeSqpOptions(), false, a.sqpIterations,
                            stalledObjectiveAcceptance(io), a.tol, pass);
  }
  if (shipped) {
    const Settings s = shippedSettings();
    j["ce_shipped"] = ceBlock(s, io, a.tol, pass);
    if (!a.ceOnly)
      j["tube_shipped"] = tubeBlock(s, tubeSqpOptions(), true, a.sqpIterations, io, a.tol, pass);
    // The full problem (docs/solver.md: neither solver converges on it yet), on request;
    // with the controller's start SQP (trust radius 0.03, tube_controller.hpp).
    if (!a.ceOnly && a.settings == "all")
      j["tube_shipped_full"] = tubeBlock(s, tubeStartSqpOptions(), false, a.sqpIterations,
                                         stalledObjectiveAcceptance(io), a.tol, pass);
  }
  j["tolerance"] = a.tol;
  j["pass"] = pass;
  if (a.json) {
    out << j.dump() << "\n";
  } else {
    out << std::setprecision(6);
    for (auto& [name, r] : j.items()) {
      if (!r.is_object()) continue;
      out << name << ": rel_cost_diff " << r["rel_cost_diff"].get<double>() << ", max_primal_diff "
          << r["max_primal_diff"].get<double>() << ", violations SQP "
          << r["sqp_violation"].get<double>() << " Ipopt " << r["ipopt_violation"].get<double>()
          << ", Ipopt " << r["ipopt_status"].get<std::string>() << " (" << r["ipopt_iterations"]
          << " it), SQP " << r["sqp_status"].get<std::string>() << " (" << r["sqp_iterations"]
          << " it)\n";
    }
    out << (pass ? "agree" : "DO NOT AGREE") << " (tolerance " << a.tol << ")\n";
  }
  return pass ? 0 : 1;
}

}  // namespace tubempc::app
