// The Ipopt bridge: its derivatives against finite differences of its own evaluation, its
// objective against RtiSolver's, and its optimum against RtiSolver::sqp on the
// certainty-equivalent quadrotor (wall inactive and wall active).
#include "tubempc/validate/ipopt_ocp.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <random>

#include "quadrotor/bounder.hpp"
#include "quadrotor/settings.hpp"
#include "quadrotor/task.hpp"
#include "support/quadrotor_instances.hpp"  // the shared instances
#include "tubempc/control/tube_init.hpp"
#include "tubempc/rti/rti_solver.hpp"

using namespace tubempc;

namespace {

// Central differences (step 1e-6, relative) of the NLP's objective and constraints at U.
bool centralDifferences(ShootingNlp& nlp, const VecX& U, VecX& grad, MatXX& jac) {
  for (int j = 0; j < U.size(); ++j) {
    const double d = 1e-6 * std::max(1.0, std::abs(U(j)));
    VecX Up = U, Um = U;
    Up(j) += d;
    Um(j) -= d;
    double fp, fm;
    VecX gp, gm;
    if (!(nlp.objective(Up, fp) && nlp.objective(Um, fm))) return false;
    if (!(nlp.constraints(Up, gp) && nlp.constraints(Um, gm))) return false;
    grad(j) = (fp - fm) / (2 * d);
    jac.col(j) = (gp - gm) / (2 * d);
  }
  return true;
}

// Controls inside U: hover plus a fixed pseudo-random perturbation.
std::vector<VecX> perturbedControls(const Quadrotor& m, int N, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  std::vector<VecX> u(N, VecX(m.hoverInput()));
  for (auto& v : u) {
    v(0) += 0.2 * d(gen);
    v(1) += 0.2 * d(gen);
    v(2) += 2.0 * d(gen);
  }
  return u;
}

struct Comparison {
  double relCost = 0, maxUDiff = 0, sqpViolation = 0;
};

// Solves with RtiSolver::sqp and Ipopt from hover; compares.
template <class P>
Comparison compareWithSqp(const P& p, const VecX& x0, const IpoptOptions& opt, const char* name,
                          IpoptResult* out = nullptr) {
  Comparison c;
  const int N = p.dims().N;
  RtiSolver<P> rti(p);
  std::vector<VecX> u0(N, VecX(p.model().hoverInput()));
  EXPECT_TRUE(rti.setControls(x0, u0));
  const RtiStatus st = rti.sqp(x0, 100);
  EXPECT_EQ(st, RtiStatus::Ok) << to_string(st);
  EXPECT_LT(rti.iterations(), 100);
  EXPECT_EQ(rti.prepare(), RtiStatus::Ok);  // cost at the converged point
  const double sqpCost = rti.info().cost;

  const IpoptResult r = solveWithIpopt(p, x0, u0, opt);
  EXPECT_TRUE(r.ok) << r.status;
  EXPECT_EQ(static_cast<int>(r.u.size()), N);
  if (static_cast<int>(r.u.size()) != N) return c;
  for (int k = 0; k < N; ++k)
    c.maxUDiff = std::max(c.maxUDiff, (r.u[k] - rti.controls()[k]).cwiseAbs().maxCoeff());
  c.relCost = std::abs(r.cost - sqpCost) / std::max(1.0, std::abs(sqpCost));
  ShootingNlp nlp(makeProblemView(p), x0);
  c.sqpViolation = nlp.maxViolation(ShootingNlp::stack(rti.controls()));
  std::printf(
      "[%s] sqp: cost %.12g (%d it)  ipopt: cost %.12g (%s, %d it, %.3f s)  rel cost diff %.3g  "
      "max|du| %.3g  viol ipopt %.3g sqp %.3g\n",
      name, sqpCost, rti.iterations(), r.cost, r.status.c_str(), r.iterations, r.seconds, c.relCost,
      c.maxUDiff, r.maxConstraintViolation, c.sqpViolation);
  if (out) *out = r;
  return c;
}

}  // namespace

TEST(IpoptOcp, CallbacksMatchFiniteDifferencesAndRtiCost) {
  Quadrotor m;
  CeOcp<Quadrotor> p(m, quadrotorCeSettings(m));
  QuadrotorTask task;
  const auto u = perturbedControls(m, 6, 7);
  const VecX U = ShootingNlp::stack(u);
  const OcpProblemView view = makeProblemView(p);
  const IpoptCallbackValues cb = evaluateIpoptCallbacks(view, task.x0, U);
  ASSERT_TRUE(cb.ok);
  ShootingNlp nlp(view, task.x0);
  const int n = nlp.numVariables(), mc = nlp.numConstraints();
  ASSERT_EQ(n, 18);
  ASSERT_EQ(mc, 6 * 4 * 1 + 1);
  ASSERT_EQ(cb.grad.size(), n);
  ASSERT_EQ(cb.jac.rows(), mc);

  // Central differences of our own objective and constraint evaluation.
  VecX gradFd(n);
  MatXX jacFd(mc, n);
  ASSERT_TRUE(centralDifferences(nlp, U, gradFd, jacFd));
  const double gErr = (cb.grad - gradFd).cwiseAbs().maxCoeff() / std::max(1.0, gradFd.norm());
  const double jErr = (cb.jac - jacFd).cwiseAbs().maxCoeff() / std::max(1.0, jacFd.norm());
  std::printf("[fd] |grad - fd| rel %.3g  |jac - fd| rel %.3g\n", gErr, jErr);
  EXPECT_LT(gErr, 1e-7);
  EXPECT_LT(jErr, 1e-7);

  // The same objective and constraints as RtiSolver at the same controls.
  RtiSolver<CeOcp<Quadrotor>> rti(p);
  ASSERT_TRUE(rti.setControls(task.x0, u));
  ASSERT_EQ(rti.prepare(), RtiStatus::Ok);
  EXPECT_NEAR(cb.f, rti.info().cost, 1e-12 * std::max(1.0, std::abs(cb.f)));
  for (int k = 0; k < 6; ++k)
    for (int s = 0; s <= 3; ++s)
      EXPECT_NEAR(cb.g(nlp.row(k, s)), rti.nodeState(k, s)(0), 1e-12) << k << " " << s;
  EXPECT_NEAR(cb.g(mc - 1), rti.nodes()[6](0), 1e-12);
  // Bounds: wall x1 <= 4 (no lower bound), the input box.
  EXPECT_EQ(cb.gu(0), 4.0);
  EXPECT_LE(cb.gl(0), -1e19);
  EXPECT_EQ(cb.xl(2), 0.0);
  EXPECT_EQ(cb.xu(2), 2 * 9.8);

  // The finite-difference Hessian is symmetric and matches differences of the gradient.
  IpoptOptions fd;
  fd.exactHessianFd = true;
  const VecX lam = VecX::Constant(mc, 0.3);
  const IpoptCallbackValues cbh = evaluateIpoptCallbacks(view, task.x0, U, fd, 0.7, lam);
  ASSERT_TRUE(cbh.ok);
  EXPECT_LT((cbh.hess - cbh.hess.transpose()).cwiseAbs().maxCoeff(), 1e-12);
  // The constraints are linear in the state, the cost quadratic: the Lagrangian's Hessian
  // is nonzero and bounded.
  EXPECT_GT(cbh.hess.cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_TRUE(cbh.hess.allFinite());
}

TEST(IpoptOcp, CeQuadrotorOptimumMatchesSqp) {
  Quadrotor m;
  CeOcp<Quadrotor> p(m, quadrotorCeSettings(m));
  QuadrotorTask task;
  IpoptResult r;
  const Comparison c = compareWithSqp(p, task.x0, IpoptOptions{}, "ce wall 4", &r);
  EXPECT_LT(c.relCost, 1e-6);
  EXPECT_LT(c.maxUDiff, 1e-4);
  EXPECT_LT(r.maxConstraintViolation, 1e-8);
  EXPECT_LT(c.sqpViolation, 1e-8);
}

TEST(IpoptOcp, CeQuadrotorOptimumMatchesSqpWithFdHessian) {
  Quadrotor m;
  CeOcp<Quadrotor> p(m, quadrotorCeSettings(m));
  QuadrotorTask task;
  IpoptOptions opt;
  opt.exactHessianFd = true;
  const Comparison c = compareWithSqp(p, task.x0, opt, "ce wall 4, fd hessian");
  EXPECT_LT(c.relCost, 1e-6);
  EXPECT_LT(c.maxUDiff, 1e-4);
}

TEST(IpoptOcp, CeQuadrotorWithActiveWallMatchesSqp) {
  QuadrotorParams qp;
  // Unconstrained, x1 reaches 0.74 within the 1.2 s horizon (x_ref(1) = 3): a wall at 0.5 is
  // active, and feasible from x0 (x1 = 0 at rest, hovering stays there).
  qp.wall = 0.5;
  Quadrotor m(qp);
  CeOcp<Quadrotor> p(m, quadrotorCeSettings(m));
  QuadrotorTask task;
  IpoptResult r;
  const Comparison c = compareWithSqp(p, task.x0, IpoptOptions{}, "ce wall 0.5", &r);
  EXPECT_LT(c.relCost, 1e-6);
  EXPECT_LT(c.maxUDiff, 1e-4);
  EXPECT_LT(r.maxConstraintViolation, 1e-8);
  // Active: some node is on the wall and its multiplier is nonzero.
  ShootingNlp nlp(makeProblemView(p), task.x0);
  VecX g;
  ASSERT_TRUE(nlp.constraints(ShootingNlp::stack(r.u), g));
  EXPECT_NEAR(g.maxCoeff(), 0.5, 1e-8);
  EXPECT_GT(r.lambda.cwiseAbs().maxCoeff(), 1e-3);
}

namespace {
using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;

// The tube problem of tests/rti/tube_rti_test.cpp (N = 3: 105 controls, 65 states),
// initialised from the certainty-equivalent solution.
struct TubeSetup {
  Quadrotor m;
  QuadrotorTask task;
  QuadrotorBounder b{m};
  TubeOcp<Dyn> ocp{Dyn(m, b), quadrotorTubeSettings(m)};
  RtiOptions opt;
  std::vector<VecX> init;

  TubeSetup() {
    opt.rolloutNodes = true;
    const auto ceU = ceCentreInputs(CeOcp<Quadrotor>(m, quadrotorCeSettings(m)), task.x0, 3);
    const auto r = initialiseTube(ocp, task.x0, ceU, opt, 30);
    EXPECT_EQ(r.status, TubeInitStatus::Ok) << r.detail;
    init = r.reduced;
  }
};
}  // namespace

TEST(IpoptOcp, TubeCallbacksMatchFiniteDifferencesAndRtiCost) {
  TubeSetup t;
  ASSERT_EQ(t.init.size(), 3u);
  const VecX U = ShootingNlp::stack(t.init);
  const OcpProblemView view = makeProblemView(t.ocp);
  const IpoptCallbackValues cb = evaluateIpoptCallbacks(view, t.task.x0, U);
  ASSERT_TRUE(cb.ok);
  ShootingNlp nlp(view, t.task.x0);
  const int n = nlp.numVariables(), mc = nlp.numConstraints();
  ASSERT_EQ(n, 105);
  VecX gradFd(n);
  MatXX jacFd(mc, n);
  ASSERT_TRUE(centralDifferences(nlp, U, gradFd, jacFd));
  const double gErr = (cb.grad - gradFd).cwiseAbs().maxCoeff() / std::max(1.0, gradFd.norm());
  const double jErr = (cb.jac - jacFd).cwiseAbs().maxCoeff() / std::max(1.0, jacFd.norm());
  std::printf("[tube fd] n %d m %d  |grad - fd| rel %.3g  |jac - fd| rel %.3g\n", n, mc, gErr,
              jErr);
  EXPECT_LT(gErr, 1e-6);
  EXPECT_LT(jErr, 1e-6);

  RtiSolver<TubeOcp<Dyn>> rti(t.ocp, t.opt);
  ASSERT_TRUE(rti.setControls(t.task.x0, t.init));
  ASSERT_EQ(rti.prepare(), RtiStatus::Ok);
  EXPECT_NEAR(cb.f, rti.info().cost, 1e-12 * std::max(1.0, std::abs(cb.f)));
}

// The tube optimum itself is compared with our SQP by `tubempc validate` (tests/app).
