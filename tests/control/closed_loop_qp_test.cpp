// The QP solver on the QPs of a real closed loop (docs/qp.md, "Warm start"): the tube QPs of a
// short closed loop of the quadrotor tube controller on the default scenario, recorded after each sample and replayed
// warm-started from the previous sample's active set (the situation of the closed loop, where
// the warm start drops many rows). The QP is strictly convex, so the warm solve must agree
// with a cold solve (another active-set path) and with an independent LU solve of the KKT
// system on its final active set.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cstdio>
#include <vector>

#include "quadrotor/bounder.hpp"
#include "support/quadrotor_config.hpp"
#include "support/quadrotor_instances.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/control/ce_controller.hpp"
#include "tubempc/control/tube_controller.hpp"
#include "tubempc/qp/qp_solver.hpp"
#include "tubempc/scenario/controller_settings.hpp"
#include "tubempc/scenario/model_registry.hpp"
#include "tubempc/sim/closed_loop.hpp"

using namespace tubempc;

namespace {

using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;
using Controller = TubeController<Dyn>;
using Tube = PublishedTube<Dyn::nx, Dyn::nu>;

struct Recorded {
  DenseQp qp;
  QpSolution sol;
};

// The QP of the last RTI of every sample of a closed loop of `samples` samples, with the
// scenario's controller options, uniform disturbances and the handover delay of zero.
std::vector<Recorded> recordClosedLoop(int samples) {
  const ScenarioConfig cfg = defaultScenario();
  const Quadrotor m{quadrotorParams(cfg.model)};
  const QuadrotorBounder b{m};
  const TubeOcp<Dyn> ocp{Dyn(m, b), tubeSettings(cfg, m)};
  const TubeControllerOptions topt = tubeControllerOptions(cfg);
  const VecX x0 = cfg.task.x0;
  const auto uc = ceCentreInputs(CeOcp<Quadrotor>(m, ceSettings(cfg, m)), x0, 3);
  Controller c(ocp, tubeRtiOptions(), topt);
  Tube active = c.makeBuffer(), back = c.makeBuffer();
  c.initialise(x0, uc, &active);

  ClosedLoopOptions lo;
  detail::DisturbanceSource<Dyn::nw> dist(m.system().W, lo);
  const Mat<Dyn::nx, Dyn::nw> B = detail::disturbanceMatrix(m, x0);
  const double period = cfg.tube.loop.dt, h = 1e-4;
  const int perSample = static_cast<int>(std::lround(period / h));
  Vec<Dyn::nx> x = x0, g;
  Vec<Dyn::nu> u;
  Tube::Sample scratch;
  std::vector<Recorded> rec;
  for (int s = 0; s < samples; ++s) {
    const double t0 = s * period;
    const TubeUpdate up = c.update(t0, VecX(x), {0.0, &active}, back);
    if (up == TubeUpdate::Published) std::swap(active, back);
    if (c.solver().info().qpStatus == QpStatus::Optimal)
      rec.push_back({c.solver().qp(), c.solver().qpSolution()});
    for (int i = 0; i < perSample; ++i) {
      const double t = t0 + i * h;
      active.ratio(t, x, g);
      active.feedback(t, x, u, scratch);
      plantStep(m, x, u, Vec<Dyn::nw>(dist.at(t, B, g)), h);
    }
  }
  return rec;
}

// x and the multipliers of the KKT system on sol's active set, by a full-pivot LU of
// [H N; N^T 0] (N: the active normals as columns), independent of the solver's factors.
void kktSolve(const DenseQp& qp, const QpSolution& sol, VecX& x, VecX& yB, VecX& yC) {
  const int n = qp.nv(), nc = qp.nc();
  std::vector<int> rows;
  std::vector<double> rhs;
  for (int k = 0; k < n + nc; ++k) {
    const ActiveSide a = k < n ? sol.boundSet[k] : sol.constrSet[k - n];
    if (a == ActiveSide::Inactive) continue;
    const double lo = k < n ? qp.lb(k) : qp.lbA(k - n), hi = k < n ? qp.ub(k) : qp.ubA(k - n);
    rows.push_back(k);
    rhs.push_back(a == ActiveSide::Upper ? hi : lo);
  }
  const int q = static_cast<int>(rows.size());
  MatXX K = MatXX::Zero(n + q, n + q);
  K.topLeftCorner(n, n) = qp.H.selfadjointView<Eigen::Upper>();
  VecX r(n + q);
  r.head(n) = -qp.g;
  for (int j = 0; j < q; ++j) {
    const int k = rows[j];
    VecX a = VecX::Zero(n);
    if (k < n)
      a(k) = 1.0;
    else
      a = qp.A.row(k - n).transpose();
    K.col(n + j).head(n) = a;  // H x + g + N y = 0
    K.row(n + j).head(n) = a.transpose();
    r(n + j) = rhs[j];
  }
  const VecX s = K.fullPivLu().solve(r);
  x = s.head(n);
  yB = VecX::Zero(n);
  yC = VecX::Zero(nc);
  for (int j = 0; j < q; ++j) {
    const int k = rows[j];
    if (k < n)
      yB(k) = s(n + j);
    else
      yC(k - n) = s(n + j);
  }
}

double relInf(const VecX& a, const VecX& b) {
  return (a - b).lpNorm<Eigen::Infinity>() / std::max(1.0, b.lpNorm<Eigen::Infinity>());
}

}  // namespace

TEST(QpClosedLoop, WarmStartedTubeQpsAgreeWithColdSolvesAndTheKktSystem) {
  const std::vector<Recorded> rec = recordClosedLoop(16);
  ASSERT_GE(rec.size(), 12u);
  const int n = rec[0].qp.nv(), nc = rec[0].qp.nc();
  QpOptions warmOpt = tubeRtiOptions().qp, coldOpt = warmOpt;
  coldOpt.warmStart = false;
  double worstCold = 0, worstColdY = 0, worstKkt = 0, worstKktY = 0;
  int drops = 0, solves = 0;
  for (std::size_t i = 1; i < rec.size(); ++i) {
    const DenseQp& qp = rec[i].qp;
    DenseQpSolver warm(n, nc, warmOpt), prepared(n, nc, warmOpt), cold(n, nc, coldOpt);
    QpSolution sw(n, nc), sp(n, nc), sc(n, nc);
    warm.setWarmStart(rec[i - 1].sol);
    ASSERT_EQ(warm.solve(qp, sw), QpStatus::Optimal) << "sample " << i;
    ASSERT_GT(sw.info.warmStartCount, 0);
    drops += sw.info.iterations;
    ++solves;
    // The RTI's split (prepare, then solve) gives the same result bit for bit.
    prepared.setWarmStart(rec[i - 1].sol);
    ASSERT_EQ(prepared.prepare(qp), QpPrepareStatus::Ready);
    ASSERT_EQ(prepared.solve(qp, sp), QpStatus::Optimal);
    EXPECT_TRUE(sp.info.prepared);
    EXPECT_TRUE(sp.x == sw.x && sp.yBound == sw.yBound && sp.yConstr == sw.yConstr) << i;
    // Another active-set path: the cold start.
    ASSERT_EQ(cold.solve(qp, sc), QpStatus::Optimal);
    worstCold = std::max(worstCold, relInf(sw.x, sc.x));
    worstColdY =
        std::max({worstColdY, relInf(sw.yBound, sc.yBound), relInf(sw.yConstr, sc.yConstr)});
    VecX x, yB, yC;
    kktSolve(qp, sw, x, yB, yC);
    worstKkt = std::max(worstKkt, relInf(sw.x, x));
    worstKktY = std::max({worstKktY, relInf(sw.yBound, yB), relInf(sw.yConstr, yC)});
  }
  // Warm and cold paths end at the same point; both satisfy the KKT conditions of the active
  // set to round-off (measured: docs/qp.md, "Warm start"; the bound leaves room for the
  // primal tolerance, 1e-9, should a weakly active row end in one set only).
  EXPECT_LE(worstCold, 1e-9);
  EXPECT_LE(worstColdY, 1e-9);
  EXPECT_LE(worstKkt, 1e-9);
  EXPECT_LE(worstKktY, 1e-9);
  char buf[160];
  std::snprintf(buf, sizeof buf, "x cold %.2g kkt %.2g, y cold %.2g kkt %.2g, %d steps / %d solves",
                worstCold, worstKkt, worstColdY, worstKktY, drops, solves);
  RecordProperty("agreement", buf);
  std::printf("[closed-loop QPs] %s\n", buf);
}
