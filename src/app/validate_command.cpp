// `tubempc validate`: our SQP iterated to convergence against Ipopt on the same discretised
// NLP (same RK4, costs, constraints), for certainty-equivalent and tube MPC from the paper's x0.
#include <iomanip>
#include <nlohmann/json.hpp>

#include "tubempc/app/commands.hpp"
#include "tubempc/control/tube_controller.hpp"
#include "tubempc/control/tube_init.hpp"
#include "tubempc/core/timer.hpp"
#include "tubempc/model/quadrotor_bounder.hpp"
#include "tubempc/ocp/quadrotor_settings.hpp"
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
          {"sqp_seconds", tOurs}};
}
}  // namespace

int runValidate(const ValidateArgs& a, std::ostream& out) {
  const Quadrotor m;
  const QuadrotorTask task;
  bool pass = true;
  IpoptOptions io;
  io.maxIter = a.ipoptIterations;
  nlohmann::json j;
  {
    const CeOcp<Quadrotor> ocp(m, quadrotorCeSettings(m, task));
    RtiSolver<CeOcp<Quadrotor>> rti(ocp);
    j["ce"] = compare(ocp, rti, task.x0, std::vector<VecX>(6, VecX(m.hoverInput())), 100, io, a.tol,
                      pass);
  }
  if (!a.ceOnly) {
    const QuadrotorBounder b(m);
    TubeOcp<Dyn> ocp(Dyn(m, b), quadrotorTubeSettings(m, task));
    const RtiOptions opt = tubeSqpOptions();
    const auto uc = ceCentreInputs(CeOcp<Quadrotor>(m, quadrotorCeSettings(m, task)), task.x0, 3);
    const auto init = initialiseTube(ocp, task.x0, uc, opt, 30);
    if (init.status != TubeInitStatus::Ok)
      throw InvalidInput(std::string("validate: tube initialisation failed: ") + init.detail);
    RtiSolver<TubeOcp<Dyn>> rti(ocp, opt);
    j["tube"] = compare(ocp, rti, task.x0, init.reduced, a.sqpIterations,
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
          << r["max_primal_diff"].get<double>() << ", Ipopt "
          << r["ipopt_status"].get<std::string>() << " (" << r["ipopt_iterations"] << " it), SQP "
          << r["sqp_status"].get<std::string>() << " (" << r["sqp_iterations"] << " it)\n";
    }
    out << (pass ? "agree" : "DO NOT AGREE") << " (tolerance " << a.tol << ")\n";
  }
  return pass ? 0 : 1;
}

}  // namespace tubempc::app
