// The registered models (models/<name>/, docs/models.md) with the automatic bounder
// (tube/auto_bounder.hpp): their operating points are equilibria; for every registered model
// the bounder is valid on samples of the remainder, and the heuristic tube of method section 4
// holds the plant under the boundary feedback law for uniform, boundary and adversarial
// disturbances in W (and does not for disturbances far outside W: the check can fail).
#include <gtest/gtest.h>

#include <cstdio>
#include <random>
#include <string_view>
#include <tuple>
#include <vector>

#include "chemostat/chemostat.hpp"
#include "cstr/cstr.hpp"
#include "pendulum/pendulum.hpp"
#include "pvtol/pvtol.hpp"
#include "quadrotor/quadrotor.hpp"
#include "quadtank/quadtank.hpp"
#include "test_util.hpp"
#include "tubempc/app/commands.hpp"
#include "tubempc/compose/dispatch.hpp"
#include "tubempc/model/derivatives.hpp"
#include "tubempc/model/equilibrium.hpp"
#include "tubempc/scenario/model_registry.hpp"
#include "tubempc/sim/invariant_sim.hpp"
#include "tubempc/sim/lqr_tube_check.hpp"
#include "tubempc/tube/auto_bounder.hpp"
#include "vanderpol/vanderpol.hpp"

using namespace tubempc;

namespace {

// (n)^T Omega^+ n over samples (xi, w) in E(q, Q) x W, interior and boundary: must be <= 1
// for Omega, the bound at (q, Q) (and u_x, K) under test. n is the remainder of the closed-loop
// field F(x, w) = f(x, w) + G(x) (u_x - K (x - q)) (method section 11), which for a constant G
// is f's own remainder.
template <class M>
double worstRemainderRatio(const M& m, const Vec<M::nx>& q, const Mat<M::nx, M::nx>& Q,
                           const Vec<M::nu>& ux, const Mat<M::nu, M::nx>& K,
                           const Mat<M::nx, M::nx>& Om, std::mt19937_64& rng, int samples) {
  constexpr int nx = M::nx, nw = M::nw, nu = M::nu;
  const auto& W = m.system().W;
  Mat<nx, nx> A;
  Mat<nx, nw> B;
  Mat<nx, nu> G;
  linearizeField(m, q, ux, W.q, A, B, G);
  A -= G * K;  // A_cl
  const auto F = [&](const Vec<nx>& x, const Vec<nw>& w, Vec<nx>& out) {
    fieldRhs<M, double>(m, x, Vec<nu>(ux - K * (x - q)), w, out);
  };
  Vec<nx> f0, f1;
  F(q, W.q, f0);
  const Mat<nx, nx> Lq = ellipsoidFactor<nx>(Q);
  const Mat<nw, nw> Lw = ellipsoidFactor<nw>(W.Q);
  const Mat<nx, nx> pinv = Om.completeOrthogonalDecomposition().pseudoInverse();
  std::normal_distribution<double> n01;
  double worst = 0;
  for (int s = 0; s < samples; ++s) {
    Vec<nx> a;
    Vec<nw> c;
    for (int i = 0; i < nx; ++i) a(i) = n01(rng);
    for (int i = 0; i < nw; ++i) c(i) = n01(rng);
    a /= a.norm();
    c /= c.norm();
    if (s % 2) {  // interior points too
      a *= std::uniform_real_distribution<double>(0, 1)(rng);
      c *= std::uniform_real_distribution<double>(0, 1)(rng);
    }
    const Vec<nx> xi = q + Lq * a;
    const Vec<nw> w = W.q + Lw * c;
    F(xi, w, f1);
    const Vec<nx> n = f1 - f0 - A * (xi - q) - B * (w - W.q);
    worst = std::max(worst, n.dot(pinv * n));
    for (int i = 0; i < nx; ++i)  // rows without a bound must carry no remainder
      if (Om(i, i) == 0 && std::abs(n(i)) > 1e-9) return INFINITY;
  }
  return worst;
}

// The type of each registered model, for the checks that need its right-hand side: the
// registry hands out commands, not types. A registered model missing here fails
// ModelsAutoBounder.RemainderLiesInOmegaOnEveryRegisteredModel, naming it.
template <class M, class P>
struct Typed {
  using Model = M;
  using Params = P;
};
using RegisteredTypes = std::tuple<Typed<Quadrotor, QuadrotorParams>, Typed<Cstr, CstrParams>,
                                   Typed<QuadTank, QuadTankParams>, Typed<Pendulum, PendulumParams>,
                                   Typed<VanDerPol, VanDerPolParams>, Typed<Pvtol, PvtolParams>,
                                   Typed<Chemostat, ChemostatParams>>;

// Calls f(Typed<M, P>{}) for the type of the model named `name`; false when it has none here.
template <class F>
bool withModelType(std::string_view name, F&& f) {
  return std::apply(
      [&](auto... t) {
        return ((name == decltype(t)::Model::kName ? (f(t), true) : false) || ...);
      },
      RegisteredTypes{});
}

struct Sampled {
  int tubes = 0, refused = 0;
  double worst = 0;
  double worstShrunk = 0;  ///< the same with Omega / 5: a bound too small, which must show
};

// The remainder check on random tubes where the model's scenario runs: centres on the way from
// task.x0 to task.xref, jittered, with correlated shapes of 0.2 to 2 times `radius` (the
// semi-axes a heuristic tube of the model reaches); for a G(x), centre inputs anywhere in U
// and gains with entries up to tube.K_max.
template <class M, class P>
Sampled sampleAutoBounder(const ScenarioConfig& c, const std::vector<double>& radius,
                          std::mt19937_64& rng) {
  constexpr int nx = M::nx;
  const M m(modelParams<P>(c.model));
  const AutoBounder<M> b(m);
  const Vec<nx> x0(c.task.x0), xref(c.task.xref);
  Vec<nx> r;
  for (int i = 0; i < nx; ++i) r(i) = radius[static_cast<std::size_t>(i)];
  std::uniform_real_distribution<double> u01(0, 1), scale(0.2, 2.0);
  std::normal_distribution<double> n01;
  Sampled out;
  for (; out.tubes < 40; ++out.tubes) {
    Vec<nx> q = x0 + u01(rng) * (xref - x0), sd;
    for (int i = 0; i < nx; ++i) {
      q(i) += 0.5 * r(i) * n01(rng);
      sd(i) = scale(rng) * r(i);
    }
    Mat<nx, nx> C = tubempc::testing::randomSpd<nx>(rng, 0.05, 1.0);
    const Vec<nx> d = C.diagonal().cwiseSqrt().cwiseInverse();
    C = d.asDiagonal() * C * d.asDiagonal();
    Mat<nx, nx> Q = sd.asDiagonal() * C * sd.asDiagonal();
    Q = 0.5 * (Q + Q.transpose());
    Vec<M::nu> ux = equilibriumInput(m, xref);
    Mat<M::nu, nx> K = Mat<M::nu, nx>::Zero();
    Mat<nx, nx> Om;
    bool valid = false;
    if constexpr (StateInputGain<M>) {
      const auto& U = m.system().U;
      for (int l = 0; l < M::nu; ++l) {
        ux(l) = U.lo(l) + u01(rng) * (U.hi(l) - U.lo(l));
        for (int j = 0; j < nx; ++j) K(l, j) = c.tube.Kmax * (2 * u01(rng) - 1);
      }
      valid = b.template omega<double>(q, Q, ux, K, Om);
    } else {
      valid = b.template omega<double>(q, Q, Om);
    }
    if (!valid) {
      ++out.refused;
      continue;
    }
    out.worst = std::max(out.worst, worstRemainderRatio(m, q, Q, ux, K, Om, rng, 4000));
    out.worstShrunk =
        std::max(out.worstShrunk, worstRemainderRatio<M>(m, q, Q, ux, K, 0.2 * Om, rng, 200));
  }
  return out;
}

// `tubempc tube-check CONFIG` with `runs` runs (its defaults otherwise, the start tube's size
// from the scenario: what step 4 of docs/tutorial.md asks of a new model).
LqrTubeCheck commandCheck(const ScenarioConfig& c, int runs, double disturbanceScale = 1.0) {
  LqrTubeCheck s = app::tubeCheckDefaults(c);
  s.check.runs = runs;
  s.check.jobs = 1;
  s.check.disturbanceScale = disturbanceScale;
  return s;
}

// The model's default scenario with the automatic bounder (the quadrotor's default is Lemma 1).
ScenarioConfig withAutoBounder(const ModelEntry& e) {
  ScenarioConfig c = e.defaults();
  c.tube.bounder = "auto";
  return c;
}

LqrTubeCheck checkOptions(double horizon, int intervals, double fine, double hold, int runs) {
  LqrTubeCheck s;
  s.horizon = horizon;
  s.intervals = intervals;
  s.steps = 6;
  s.check.runs = runs;
  s.check.fineStep = fine;
  s.check.disturbanceHold = hold;
  s.check.jobs = 1;
  return s;
}

}  // namespace

TEST(Cstr, OperatingPointIsAnEquilibrium) {
  const Cstr m;
  EXPECT_NEAR(m.operatingConcentration(), 0.5, 1e-3);
  EXPECT_NEAR(m.equilibriumInput()(0), 300.0, 0.01);
  EXPECT_LT(equilibriumResidual(m, Vec<2>::Zero(), m.equilibriumInput()), 1e-9);
  EXPECT_THROW(Cstr(CstrParams{.k0 = -1}), InvalidInput);
}

TEST(QuadTank, EquilibriumHoldsTheLowerLevels) {
  const QuadTank m;
  Vec<4> x;
  Vec<2> u;
  m.equilibrium(12.4, 12.7, x, u);
  EXPECT_LT(equilibriumResidual(m, x, u), 1e-12);
  EXPECT_GT(u.minCoeff(), 0.0);
  EXPECT_LT(u.maxCoeff(), m.params().uMax);
  EXPECT_THROW(m.equilibrium(1.0, 19.0, x, u), InvalidInput);  // needs a negative voltage
}

// Every registered model's automatic bounder, through the registry: a model added under
// models/ is checked without editing this file. Its heuristic tube along the LQR path holds the
// plant under the feedback law for uniform, boundary and adversarial disturbances in W, and
// disturbances far outside W break it (the check can fail on each model).
TEST(ModelsAutoBounder, EveryRegisteredModelsTubeHoldsAndBreaksFarOutsideW) {
  for (const ModelEntry* e : registeredModels()) {
    SCOPED_TRACE(e->name);
    const ScenarioConfig c = withAutoBounder(*e);
    const TubeCheckReport rep = scenarioTubeCheck(c, commandCheck(c, 3));  // each disturbance kind
    EXPECT_EQ(rep.bounder, "auto");
    ASSERT_EQ(rep.status, HeuristicStatus::Ok) << to_string(rep.status);
    ASSERT_TRUE(rep.result.ok);
    EXPECT_LE(rep.result.maxTubeRatio, 1.0 + 1e-6);
    EXPECT_EQ(rep.result.inputBoundViolations, 0);
    EXPECT_EQ(rep.result.fineGridIndefinite, 0);
    LqrTubeCheck far = commandCheck(c, 3, 6.0);
    far.check.fineStep = 1e-4;  // leaving the tube by far needs no fine grid to be seen
    EXPECT_GT(scenarioTubeCheck(c, far).result.maxTubeRatio, 1.0);
  }
}

// Every registered model's automatic bounder on samples of the linearisation remainder, on
// tubes of the size its heuristic tube reaches.
TEST(ModelsAutoBounder, RemainderLiesInOmegaOnEveryRegisteredModel) {
  EXPECT_FALSE(withModelType("no-such-model", [](auto) {}));  // a missing type is seen
  std::mt19937_64 rng(11);
  for (const ModelEntry* e : registeredModels()) {
    SCOPED_TRACE(e->name);
    const ScenarioConfig c = withAutoBounder(*e);
    LqrTubeCheck size = commandCheck(c, 1);
    size.check.fineStep = 1e-3;  // only the tube's end is looked at: a coarse grid will do
    const TubeCheckReport rep = scenarioTubeCheck(c, size);
    ASSERT_EQ(rep.status, HeuristicStatus::Ok) << to_string(rep.status);
    const std::vector<double>& radius = rep.result.tubeRadiusEnd;
    ASSERT_EQ(radius.size(), static_cast<std::size_t>(e->nx));
    Sampled s;
    const bool typed = withModelType(e->name, [&](auto t) {
      using T = decltype(t);
      s = sampleAutoBounder<typename T::Model, typename T::Params>(c, radius, rng);
    });
    ASSERT_TRUE(typed) << "model " << e->name << " has no type in RegisteredTypes "
                       << "(tests/models/models_test.cpp): add its model and parameter types";
    std::printf("%s: %d tubes (%d refused), worst ratio %.4f, with Omega / 5 %.4f\n",
                std::string(e->name).c_str(), s.tubes, s.refused, s.worst, s.worstShrunk);
    EXPECT_LE(s.worst, 1.0 + 1e-9);
    EXPECT_GT(s.worstShrunk, 1.0);  // the check can fail on this model
    EXPECT_LE(s.refused, s.tubes / 2) << s.refused << " of " << s.tubes << " tubes refused";
  }
}

// A box reaching an empty tank has no valid bound (sqrt is not differentiable at 0).
TEST(ModelsAutoBounder, QuadTankHasNoBoundWhereATankRunsEmpty) {
  const QuadTank m;
  const AutoBounder<QuadTank> b(m);
  Vec<4> xe;
  Vec<2> ue;
  m.equilibrium(12.4, 12.7, xe, ue);
  Mat<4, 4> Om;
  EXPECT_TRUE(b.omega<double>(xe, (0.01 * xe.cwiseAbs2()).asDiagonal().toDenseMatrix(), Om));
  EXPECT_FALSE(b.omega<double>(xe, (4.0 * xe.cwiseAbs2()).asDiagonal().toDenseMatrix(), Om));
}

TEST(ModelsTubeCheck, CstrHeuristicTubeHoldsUnderEveryDisturbanceKind) {
  const Cstr m;
  const AutoBounder<Cstr> b(m);
  const TubeDynamics<Cstr, AutoBounder<Cstr>> dyn(m, b);
  const Vec<2> x0(0.05, -4.0), xref = Vec<2>::Zero();
  // Minutes. The low level must run fast against the closed loop (|A + G K| ~ 40 / min):
  // at a fine step of 1e-3 min (60 ms) the held feedback law let the plant reach a ratio of
  // 1.48, at 1e-4 min 1.009, at 1e-5 min (0.6 ms) 1.0000 (Theorem 1 is for the continuous law).
  LqrTubeCheck s = checkOptions(0.5, 5, 1e-5, 0.01, 60);
  const TubeCheckReport rep = runLqrTubeCheck(dyn, x0, xref, m.equilibriumInput(), s);
  ASSERT_EQ(rep.status, HeuristicStatus::Ok) << to_string(rep.status);
  ASSERT_TRUE(rep.result.ok);
  EXPECT_LE(rep.result.maxTubeRatio, 1.0 + 1e-3);
  EXPECT_EQ(rep.result.inputBoundViolations, 0);
  EXPECT_EQ(rep.result.fineGridIndefinite, 0);
  // Far outside W the same check must see the plant leave the tube.
  s.check.disturbanceScale = 6.0;
  const TubeCheckReport out = runLqrTubeCheck(dyn, x0, xref, m.equilibriumInput(), s);
  EXPECT_GT(out.result.maxTubeRatio, 1.0);
}

TEST(ModelsTubeCheck, QuadTankHeuristicTubeHoldsUnderEveryDisturbanceKind) {
  const QuadTank m;
  const AutoBounder<QuadTank> b(m);
  const TubeDynamics<QuadTank, AutoBounder<QuadTank>> dyn(m, b);
  Vec<4> xref, x0;
  Vec<2> uref, u0;
  m.equilibrium(12.4, 12.7, xref, uref);
  m.equilibrium(12.0, 12.5, x0, u0);
  // Seconds. Over 60 s the tube outgrows the pumps' room: no gain keeps (7) (the heuristic
  // says so, AlphaNotFound); 20 s holds, and the MPC re-plans every few seconds anyway.
  LqrTubeCheck s = checkOptions(20.0, 5, 0.02, 1.0, 60);
  s.centreMargin = 0.2;
  const TubeCheckReport rep = runLqrTubeCheck(dyn, x0, xref, uref, s);
  ASSERT_EQ(rep.status, HeuristicStatus::Ok) << to_string(rep.status);
  ASSERT_TRUE(rep.result.ok);
  EXPECT_LE(rep.result.maxTubeRatio, 1.0 + 1e-3);
  EXPECT_EQ(rep.result.inputBoundViolations, 0);
  s.check.disturbanceScale = 6.0;
  const TubeCheckReport out = runLqrTubeCheck(dyn, x0, xref, uref, s);
  EXPECT_GT(out.result.maxTubeRatio, 1.0);
}

// The robust invariant set (docs/invariant.md) with the automatic bounder: found, verified in
// double precision, and held in simulation from the set's boundary under adversarial
// disturbances in W; broken by disturbances twice outside W (quadruple tank: the simulation
// check can fail on this model too). In this file to share its AutoBounder instances.
namespace {

template <class M>
void expectVerified(const M& m, const InvariantSet<M::nx, M::nu>& set) {
  ASSERT_EQ(set.status, InvariantStatus::Ok) << M::kName << ": " << to_string(set.status);
  const InvariantCheck c = checkInvariantSet(m, AutoBounder<M>(m), set.xref, set.uref, set.Q, set.K,
                                             set.lambda, set.kappa);
  EXPECT_TRUE(c.ok()) << M::kName;
  EXPECT_LE(c.maxEigPhi, 0);
  EXPECT_GE(c.inputMarginMin, 0);
  EXPECT_GE(c.stateMarginMin, 0);
  Vec<M::nx> f;
  m.template f<double>(set.xref, m.system().W.q, f);
  EXPECT_LT((f + m.system().G * set.uref).norm(), 1e-9);  // u_ref holds the equilibrium
}

TEST(ModelsInvariantSet, QuadTankSetIsVerifiedAndHoldsUnderAdversarialDisturbances) {
  if (!haveSdpSolver()) GTEST_SKIP() << "built without DSDP (-DTUBEMPC_WITH_DSDP=OFF)";
  const QuadTank m;
  Vec<4> x;
  Vec<2> u;
  m.equilibrium(12, 12, x, u);
  InvariantSetOptions o;
  o.lambdaMax = 1e4;  // the tanks' time constants are minutes: 1/lambda must be small
  o.kappaMax = 1e5;
  o.grid = 5;
  o.refine = 4;
  o.radii = {0.1, 0.3, 0.6};
  o.radiusScale = x;  // D as a fraction of each level: the upper tanks are near empty
  const auto set = computeInvariantSet(m, AutoBounder<QuadTank>(m), x, o);
  expectVerified(m, set);
  EXPECT_LT((set.uref - u).norm(), 1e-9);
  InvariantSimOptions so;
  so.starts = 20;
  so.duration = 20.0;  // [s]
  so.step = 1e-3;
  const InvariantSimResult r = simulateInvariantSet(m, set, so);
  EXPECT_LE(r.maxRatio, 1 + 1e-6);
  EXPECT_EQ(r.inputViolations, 0);
  so.scale = 2.0;
  EXPECT_GT(simulateInvariantSet(m, set, so).maxRatio, 1.01);
}

TEST(ModelsInvariantSet, CstrSetIsVerifiedAndHoldsUnderAdversarialDisturbances) {
  if (!haveSdpSolver()) GTEST_SKIP() << "built without DSDP (-DTUBEMPC_WITH_DSDP=OFF)";
  const Cstr m;
  InvariantSetOptions o;
  o.grid = 5;
  o.refine = 4;
  o.radii = {0.003, 0.01, 0.03, 0.1};
  const auto set = computeInvariantSet(m, AutoBounder<Cstr>(m), Vec<2>::Zero(), o);
  expectVerified(m, set);
  EXPECT_NEAR(set.uref(0), m.equilibriumInput()(0), 1e-9);
  InvariantSimOptions so;
  so.starts = 10;
  so.duration = 2.0;  // [min]
  so.step = 1e-5;     // the reaction's fast mode (docs/models.md)
  const InvariantSimResult r = simulateInvariantSet(m, set, so);
  EXPECT_LE(r.maxRatio, 1 + 1e-6);
  EXPECT_EQ(r.inputViolations, 0);

  // The largest scaled copy of that set (the one tubes reach): verified too, and it contains
  // the smallest, Q_large >= scale Q_small with scale > 1.
  o.objective = InvariantObjective::Largest;
  const auto big = computeInvariantSet(m, AutoBounder<Cstr>(m), Vec<2>::Zero(), o);
  expectVerified(m, big);
  EXPECT_NEAR(big.smallestTrace, set.trace, 1e-9 * set.trace);
  EXPECT_GT(big.scale, 10.0);
  const Eigen::Matrix2d gap = big.Q - 0.999 * big.scale * set.Q;
  EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(gap).eigenvalues().minCoeff(), 0);
  EXPECT_LE(big.Q(0, 0), 0.1 * 0.1 * (1 + 1e-6));  // the largest radius bounds it
  const InvariantSimResult rb = simulateInvariantSet(m, big, so);
  EXPECT_LE(rb.maxRatio, 1 + 1e-6);
  EXPECT_EQ(rb.inputViolations, 0);
}

}  // namespace
