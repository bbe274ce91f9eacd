// The tube OCP with the settings that ship (the default scenario, examples/quadrotor.toml:
// 6 RK4 steps, the hover-LQR terminal cost P_T and the braking-tail terminal rows): the
// terminal residual and constraints have the Jacobians of central differences and the
// documented values, the Ipopt bridge's derivatives of the whole NLP match central
// differences and its cost is RtiSolver's, and `tubempc validate --settings shipped` finds
// our SQP and Ipopt at the same optimum.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <random>

#include "quadrotor/bounder.hpp"
#include "support/quadrotor_config.hpp"
#include "support/quadrotor_instances.hpp"  // the shared instances
#include "test_util.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/control/tube_init.hpp"
#include "tubempc/core/ellipsoid.hpp"
#include "tubempc/tube/sym_pack.hpp"
#include "tubempc/validate/ipopt_ocp.hpp"

using namespace tubempc;
using tubempc::testing::fdJacobian;

namespace {
using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;
using Ocp = TubeOcp<Dyn>;

struct ShippedTube {
  ScenarioConfig cfg = defaultScenario();
  Quadrotor m{quadrotorParams(cfg.model)};
  QuadrotorBounder b{m, QuadrotorBounder::parseForm(cfg.tube.bounder)};
  CeOcp<Quadrotor> ce{m, ceSettings(cfg, m)};
  Ocp ocp{Dyn(m, b), tubeSettings(cfg, m)};
  VecX x0 = cfg.task.x0;
  std::vector<VecX> start;  // the reduced problem's controls (method section 4)

  ShippedTube() {
    const auto init =
        initialiseTube(ocp, x0, ceCentreInputs(ce, x0, ocp.dims().N), tubeRtiOptions(), 30);
    EXPECT_EQ(init.status, TubeInitStatus::Ok) << init.detail;
    start = init.reduced;
  }
  // The terminal state z_N = (q, packed Q) of a rollout of u from x0.
  VecX terminalState(const std::vector<VecX>& u) const {
    RtiSolver<Ocp> rti(ocp, tubeRtiOptions());
    EXPECT_TRUE(rti.setControls(x0, u));
    return rti.nodes().back();
  }
  NodeEval terminal(const VecX& z) const {
    const OcpDims& d = ocp.dims();
    NodeEval e(d.nx, d.nu, d.nrT, d.nhT);
    EXPECT_TRUE(ocp.terminal(z, e, true));
    return e;
  }
};

double relErr(const MatXX& a, const MatXX& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}
}  // namespace

TEST(ShippedSettings, TerminalJacobiansMatchCentralDifferences) {
  const ShippedTube t;
  const OcpDims& d = t.ocp.dims();
  constexpr int nx = Quadrotor::nx;
  ASSERT_EQ(d.nrT, nx);  // the LQR cost-to-go of the centre
  ASSERT_EQ(d.nhT, t.cfg.tube.braking.points * t.m.system().X.count());  // the tail rows
  const VecX zN = t.terminalState(t.start);
  // A second point: the centre moved towards the wall and faster, the tube 1.5 times wider.
  VecX z2 = zN;
  z2(0) += 0.5;
  z2(3) += 0.3;
  z2.tail(d.nx - nx) *= 1.5;
  const TubeOcpSettings& s = t.ocp.settings();
  for (const VecX& z : {zN, z2}) {
    const NodeEval e = t.terminal(z);
    const MatXX Jr = fdJacobian([&](const VecX& y) { return VecX(t.terminal(y).r); }, z);
    const MatXX Jh = fdJacobian([&](const VecX& y) { return VecX(t.terminal(y).h); }, z);
    EXPECT_LT(relErr(e.Jr.leftCols(d.nx), Jr), 1e-8);
    EXPECT_LT(relErr(e.Jh.leftCols(d.nx), Jh), 1e-7);
    // The terminal node depends on the state only.
    EXPECT_EQ(e.Jr.rightCols(d.nu).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ(e.Jh.rightCols(d.nu).cwiseAbs().maxCoeff(), 0.0);
    // The values docs/solver.md states: 1/2 |r|^2 = (q - x_ref)^T P_T (q - x_ref) and
    // h_r = a_r^T q + sqrt(C_r^T Q C_r) <= b_r.
    const VecX dq = z.head(nx) - s.xref;
    EXPECT_NEAR(0.5 * e.r.squaredNorm(), dq.dot(s.PT * dq), 1e-10 * dq.squaredNorm());
    Mat<nx, nx> Q;
    unpackSym<nx>(z.tail(d.nx - nx), Q);
    for (int r = 0; r < d.nhT; ++r) {
      const Vec<nx> C = s.tail.C.col(r);
      EXPECT_NEAR(e.h(r), s.tail.A.col(r).dot(z.head(nx)) + std::sqrt(C.dot(Q * C)), 1e-12);
      EXPECT_EQ(e.hhi(r), s.tail.b(r));
    }
  }
}

// The terminal containment row of tube.terminal_set (docs/invariant.md) for a set E(c, R)
// around x_ref: g = |R^-1/2 (q - c)| + sqrt(trace(R^-1 Q)) and its gradient (hard: a
// constraint row g <= 1; soft: the residual sqrt(2 w) max(0, g - 1)), and g <= 1 is sufficient:
// sampled points of E(q, Q) lie in E(c, R).
TEST(ShippedSettings, TerminalSetRowMatchesCentralDifferencesAndImpliesContainment) {
  const ShippedTube base;
  constexpr int nx = Quadrotor::nx;
  TubeOcpSettings s = base.ocp.settings();
  Mat<nx, nx> R = Mat<nx, nx>::Identity();
  for (int i = 0; i < nx; ++i) R(i, i) = 0.02 * (i + 1);
  R(0, 1) = R(1, 0) = 0.005;
  s.terminalSet.centre = s.xref;
  s.terminalSet.shape = R;
  s.terminalSet.weight = 50.0;
  const Eigen::LLT<Mat<nx, nx>> lltR(R);
  for (auto mode :
       {TubeOcpSettings::TerminalSet::Mode::Hard, TubeOcpSettings::TerminalSet::Mode::Soft}) {
    s.terminalSet.mode = mode;
    const bool hard = mode == TubeOcpSettings::TerminalSet::Mode::Hard;
    const Ocp ocp(Dyn(base.m, base.b), s);
    const OcpDims& d = ocp.dims();
    auto eval = [&](const VecX& z) {
      NodeEval e(d.nx, d.nu, d.nrT, d.nhT);
      EXPECT_TRUE(ocp.terminal(z, e, true));
      return e;
    };
    // Inside (g < 1) and outside (g > 1): q near c, Q a fraction of R.
    for (double f : {0.03, 0.3}) {
      VecX z(d.nx);
      Vec<nx> q = s.xref;
      q(0) += 0.4 * std::sqrt(f * R(0, 0));
      q(4) -= 0.3 * std::sqrt(f * R(4, 4));
      z.head(nx) = q;
      packSym<nx>(Mat<nx, nx>(f * R), z.tail(d.nx - nx));
      const Vec<nx> dq = q - s.xref;
      const double g = std::sqrt(dq.dot(lltR.solve(dq))) + std::sqrt(f * nx);
      const NodeEval e = eval(z);
      if (hard) {
        ASSERT_EQ(d.nhT, base.ocp.dims().nhT + 1);
        EXPECT_NEAR(e.h(d.nhT - 1), g, 1e-10);
        EXPECT_EQ(e.hhi(d.nhT - 1), 1.0);
        const MatXX Jh = fdJacobian([&](const VecX& y) { return VecX(eval(y).h); }, z);
        // 1e-6: |R^-1/2 (q - c)| is small here, so its curvature (and the differences'
        // truncation error) is large; a wrong gradient is off by O(1).
        EXPECT_LT(relErr(e.Jh.leftCols(d.nx), Jh), 1e-6);
      } else {
        ASSERT_EQ(d.nrT, base.ocp.dims().nrT + 1);
        EXPECT_NEAR(e.r(d.nrT - 1), std::sqrt(2.0 * 50.0) * std::max(g - 1, 0.0), 1e-9);
        if (g > 1) {
          const MatXX Jr = fdJacobian([&](const VecX& y) { return VecX(eval(y).r); }, z);
          EXPECT_LT(relErr(e.Jr.leftCols(d.nx), Jr), 1e-6);
        }
      }
      if (g <= 1) {  // sufficiency, on samples of E(q, Q)
        std::mt19937_64 rng(3);
        const Mat<nx, nx> L = ellipsoidFactor<nx>(Mat<nx, nx>(f * R));
        for (int i = 0; i < 2000; ++i) {
          const Vec<nx> x = sampleBoundary<nx>(q, L, rng) - s.xref;
          EXPECT_LE(x.dot(lltR.solve(x)), 1.0 + 1e-12);
        }
      }
    }
  }
}

TEST(ShippedSettings, NlpDerivativesMatchCentralDifferencesAndRtiCost) {
  const ShippedTube t;
  const OcpDims& d = t.ocp.dims();
  const VecX U = ShootingNlp::stack(t.start);
  const OcpProblemView view = makeProblemView(t.ocp);
  const IpoptCallbackValues cb = evaluateIpoptCallbacks(view, t.x0, U);
  ASSERT_TRUE(cb.ok);
  ShootingNlp nlp(view, t.x0);
  ASSERT_EQ(nlp.numVariables(), d.N * d.nu);
  ASSERT_EQ(nlp.numConstraints(), d.N * (d.steps + 1) * d.nh + d.nhT);
  auto f = [&](const VecX& u) {
    double v = NAN;
    EXPECT_TRUE(nlp.objective(u, v));
    return VecX::Constant(1, v);
  };
  auto g = [&](const VecX& u) {
    VecX v;
    EXPECT_TRUE(nlp.constraints(u, v));
    return v;
  };
  const MatXX gradFd = fdJacobian(f, U);
  const MatXX jacFd = fdJacobian(g, U);
  EXPECT_LT(relErr(cb.grad.transpose(), gradFd), 1e-6);
  EXPECT_LT(relErr(cb.jac, jacFd), 1e-6);
  // The terminal rows (the last nhT) in particular, and they depend on the controls.
  EXPECT_LT(relErr(cb.jac.bottomRows(d.nhT), jacFd.bottomRows(d.nhT)), 1e-6);
  EXPECT_GT(cb.jac.bottomRows(d.nhT).cwiseAbs().maxCoeff(), 1e-3);
  // The terminal rows are those of the OCP at the rolled-out x_N.
  const NodeEval e = t.terminal(t.terminalState(t.start));
  EXPECT_LT((cb.g.tail(d.nhT) - e.h).cwiseAbs().maxCoeff(), 1e-12);
  // RtiSolver's objective at the same controls includes the same terminal cost.
  RtiSolver<Ocp> rti(t.ocp, tubeRtiOptions());
  ASSERT_TRUE(rti.setControls(t.x0, t.start));
  ASSERT_EQ(rti.prepare(), RtiStatus::Ok);
  EXPECT_NEAR(cb.f, rti.info().cost, 1e-12 * std::abs(cb.f));
  EXPECT_GT(0.5 * e.r.squaredNorm(), 1.0);  // a cost term that matters at this point
}

// `tubempc validate --settings shipped`: our SQP and Ipopt agree on the shipped NLPs (the
// tube problem with its gains frozen at the heuristic tube's, docs/solver.md).
TEST(ShippedSettings, ValidateCommandAgreesWithIpopt) {
  const auto c = tubempc::testing::runApp("validate --settings shipped --json");
  ASSERT_EQ(c.status, 0) << c.out;
  const auto j = nlohmann::json::parse(c.out);
  EXPECT_FALSE(j.contains("ce")) << "the paper's blocks are not run";
  EXPECT_FALSE(j.contains("tube"));
  for (const char* name : {"ce_shipped", "tube_shipped"}) {
    const auto& b = j.at(name);
    EXPECT_LT(b.at("rel_cost_diff").get<double>(), 1e-8) << name;
    EXPECT_LT(b.at("max_primal_diff").get<double>(), 1e-6) << name;
    EXPECT_LT(b.at("ipopt_violation").get<double>(), 1e-8) << name;
    EXPECT_LT(b.at("sqp_violation").get<double>(), 1e-8) << name;
    EXPECT_EQ(b.at("ipopt_status"), "Solve_Succeeded") << name;
    EXPECT_EQ(b.at("sqp_status"), "ok") << name;
    EXPECT_TRUE(b.at("sqp_converged").get<bool>()) << name;
  }
  const auto& p = j.at("tube_shipped").at("problem");
  EXPECT_EQ(p.at("steps"), 6);
  EXPECT_EQ(p.at("terminal_residuals"), 10);
  EXPECT_EQ(p.at("terminal_constraints"), 30);
  EXPECT_EQ(j.at("tube_shipped").at("gains"), "frozen");
  EXPECT_GT(j.at("tube_shipped").at("terminal_min_slack").get<double>(), 0.0);
  EXPECT_TRUE(j.at("pass").get<bool>());
}
