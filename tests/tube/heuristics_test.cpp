#include "tubempc/tube/heuristics.hpp"

#include <gtest/gtest.h>

#include "quadrotor/bounder.hpp"
#include "quadrotor/task.hpp"
#include "tubempc/tube/auto_bounder.hpp"
#include "tubempc/tube/heuristic_tube.hpp"

using namespace tubempc;
using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;

namespace {
// The tube-check path: a clipped LQR centre input from x0 toward x_ref.
struct PathFixture {
  Quadrotor m;
  QuadrotorTask task;
  QuadrotorBounder b{m};
  Dyn dyn{m, b};
  Mat<3, 10> Klqr;

  PathFixture() {
    Mat<10, 10> A;
    Mat<10, 3> B;
    linearize(m, task.xref, Vec<3>::Zero().eval(), A, B);
    EXPECT_EQ((riccatiGain<10, 3>(A, m.system().G, 0.0, Klqr)), CareStatus::Ok);
  }
  HeuristicTube<Dyn> build(int intervals, double dt, int steps) const {
    const auto& U = m.system().U;
    const Vec<3> half = 0.5 * (U.hi - U.lo);
    auto centre = [&](int, const Vec<10>& q) -> Vec<3> {
      return (m.hoverInput() - Klqr * (q - task.xref))
          .cwiseMax(U.lo + 0.5 * half)
          .cwiseMin(U.hi - 0.5 * half);
    };
    return buildHeuristicTube(dyn, task.x0, 1e-4, intervals, dt, steps, centre);
  }
};
}  // namespace

TEST(Heuristics, LambdaAndKappaFormulas) {
  HeuristicOptions o;
  Mat<2, 2> Q = Mat<2, 2>::Identity() * 2.0;  // trace 4
  Mat<2, 1> B(1.0, 0.0);
  Mat<1, 1> Qw;
  Qw << 0.25;
  EXPECT_DOUBLE_EQ((heuristicLambda<2, 1>(B, Qw, Q, o)), 4.0);  // sqrt(4 / 0.25)
  Mat<2, 2> Om = Mat<2, 2>::Zero();
  EXPECT_DOUBLE_EQ(heuristicKappa<2>(Om, Q, o), o.kappaMax);  // capped where Omega = 0
  Om(0, 0) = 1.0;
  EXPECT_DOUBLE_EQ(heuristicKappa<2>(Om, Q, o), 2.0);
  Q *= 1e-10;
  EXPECT_DOUBLE_EQ((heuristicLambda<2, 1>(B, Qw, Q, o)), o.lambdaMin);
}

TEST(Heuristics, RiccatiGainSolvesTheStandardCareAndStabilisesAhat) {
  PathFixture fx;
  const auto& G = fx.m.system().G;
  for (const Vec<10>& q : {fx.task.x0, fx.task.xref}) {
    Mat<10, 10> A;
    Mat<10, 3> B;
    linearize(fx.m, q, Vec<3>::Zero().eval(), A, B);
    for (double lam : {0.1, 0.5, 2.0})
      for (double kap : {0.1, 1.0, 1000.0}) {
        const double shift = riccatiShift(lam, kap);
        const Mat<10, 10> Ahat = A + shift * Mat<10, 10>::Identity();
        Mat<3, 10> Kt;
        Mat<10, 10> P;
        ASSERT_EQ((riccatiGain<10, 3>(A, G, shift, Kt, &P)), CareStatus::Ok);
        // Method section 4, Fix: A_hat^T P + P A_hat - P G G^T P + I = 0.
        const Mat<10, 10> res =
            Ahat.transpose() * P + P * Ahat - P * G * G.transpose() * P + Mat<10, 10>::Identity();
        EXPECT_LT(res.norm() / (1.0 + (P * Ahat).norm()), 1e-12);
        EXPECT_TRUE(isHurwitz(Ahat - G * Kt));
      }
  }
}

TEST(Heuristics, TightenedBoundsHoldAtEveryNodeOfThePath) {
  PathFixture fx;
  const auto& sys = fx.m.system();
  for (int steps : {3, 10}) {
    const auto ht = fx.build(3, 0.2, steps);
    ASSERT_EQ(ht.status, HeuristicStatus::Ok) << to_string(ht.status);
    ASSERT_EQ(ht.info.size(), 3u);
    for (int k = 0; k < 3; ++k) {
      const auto& v = ht.tube.v[k];
      Mat<3, 10> K;
      Dyn::Layout::unpackK(v, K);
      const Vec<3> ux = v.segment<3>(Dyn::Layout::kUx);
      EXPECT_GT(ht.info[k].alpha, 0.0);
      EXPECT_LE(ht.info[k].alpha, 1.0);
      EXPECT_TRUE(ht.info[k].hurwitzUnscaled);
      // (7) at every RK4 node of the interval, both ends included.
      for (int s = 0; s <= steps; ++s) {
        const Mat<10, 10> Q = ht.tube.Q(k * steps + s);
        for (int i = 0; i < 3; ++i) {
          const double r = std::sqrt(K.row(i).dot(Q * K.row(i).transpose()));
          EXPECT_LE(ux(i) + r, sys.U.hi(i)) << "interval " << k << " node " << s;
          EXPECT_GE(ux(i) - r, sys.U.lo(i)) << "interval " << k << " node " << s;
        }
      }
      EXPECT_LE(ht.info[k].worstViolation7, 0.0);
    }
  }
}

TEST(Heuristics, AlphaIsLimitedByTheLargestQOfTheInterval) {
  // With alpha from the interval start alone, (7) would break at the interval end.
  PathFixture fx;
  const auto ht = fx.build(3, 0.2, 3);
  ASSERT_EQ(ht.status, HeuristicStatus::Ok);
  const auto& sys = fx.m.system();
  const auto& v = ht.tube.v[0];
  Mat<3, 10> K;
  Dyn::Layout::unpackK(v, K);
  const Vec<3> ux = v.segment<3>(Dyn::Layout::kUx);
  const double startAlpha = maxAlpha<10, 3>(sys.U, ux, K, ht.tube.Q(0));
  const double endAlpha = maxAlpha<10, 3>(sys.U, ux, K, ht.tube.Q(3));
  EXPECT_GT(startAlpha, endAlpha);  // in units of the chosen gain: the end binds
  EXPECT_GE(endAlpha, 1.0);         // and the chosen gain respects it
}

TEST(Heuristics, DefaultTraceBounderGivesTheSmallerTubeOnTheTubeCheckPath) {
  // Why "trace" is the default bounder: the tube cost is trace(P Q), and on the
  // tube-check path the trace-minimal Omega gives the smaller trace(P Q(T)).
  PathFixture fx;
  const QuadrotorTask task;
  double trPQ[2];
  int i = 0;
  for (auto form : {QuadrotorBounder::Form::Trace, QuadrotorBounder::Form::Volume}) {
    const QuadrotorBounder b(fx.m, form);
    const Dyn dyn(fx.m, b);
    const auto& U = fx.m.system().U;
    const Vec<3> half = 0.5 * (U.hi - U.lo);
    auto centre = [&](int, const Vec<10>& q) -> Vec<3> {
      return (fx.m.hoverInput() - fx.Klqr * (q - task.xref))
          .cwiseMax(U.lo + 0.5 * half)
          .cwiseMin(U.hi - 0.5 * half);
    };
    const auto ht = buildHeuristicTube(dyn, task.x0, 1e-2, 3, 0.2, 3, centre);
    ASSERT_EQ(ht.status, HeuristicStatus::Ok);
    trPQ[i++] = (task.Pdiag.asDiagonal() * ht.tube.Q(9)).trace();
  }
  EXPECT_LT(trPQ[0], trPQ[1]);
}

namespace {
// x1 decays at 0.2 whatever the input does (G moves x2 only): a slow uncontrollable mode, like
// a chemostat's mass balance. x2 carries the nonlinearity.
struct SlowMode {
  static constexpr int nx = 2, nu = 1, nw = 2;
  static constexpr const char* kName = "slow-mode";
  SlowMode() {
    sys.G << 0.0, 1.0;
    sys.U.lo << -5.0;
    sys.U.hi << 5.0;
    sys.W.q.setZero();
    sys.W.Q = 1e-2 * Mat<2, 2>::Identity();
  }
  template <class T>
  void f(const Vec<nx, T>& x, const Vec<nw, T>& w, Vec<nx, T>& out) const {
    using std::sin;
    out(0) = -0.2 * x(0) + w(0);
    out(1) = x(0) - 0.5 * sin(x(1)) + w(1);
  }
  const SystemData<nx, nu, nw>& system() const { return sys; }
  SystemData<nx, nu, nw> sys;
};
}  // namespace

// The heuristic's shift (1/2)(1/lambda + 1/kappa) at a small start tube is far above the slow
// mode's rate 0.2, so A_hat is not stabilisable there and the CARE has no solution; the
// heuristic raises lambda and kappa until it is, and the tube it builds is finite and stays
// positive definite. With caps too low for that it still fails, as it must.
TEST(Heuristics, ASlowUncontrollableModeGetsMultipliersItsCareCanSolve) {
  const SlowMode m;
  const AutoBounder<SlowMode> b(m);
  const TubeDynamics<SlowMode, AutoBounder<SlowMode>> dyn(m, b);
  const Vec<2> x0(0.5, 0.0);
  Mat<2, 2> A, B;
  linearize(m, x0, m.sys.W.q, A, B);
  const HeuristicOptions o;
  const Mat<2, 2> Q0 = 1e-4 * Mat<2, 2>::Identity();
  const double lambda0 = heuristicLambda<2, 2>(B, m.sys.W.Q, Q0, o);
  Mat<1, 2> Kt;
  ASSERT_NE((riccatiGain<2, 1>(A, m.sys.G, riccatiShift(lambda0, o.kappaMax), Kt)), CareStatus::Ok)
      << "the case under test: the unmodified heuristic shift leaves A_hat unstabilisable";
  auto centre = [](int, const Vec<2>&) { return Vec<1>::Zero().eval(); };
  const auto ht = buildHeuristicTube(dyn, x0, 1e-4, 10, 0.5, 5, centre);
  ASSERT_EQ(ht.status, HeuristicStatus::Ok) << to_string(ht.status);
  for (int k = 0; k < 10; ++k) {
    EXPECT_LT(riccatiShift(ht.info[k].lambda, ht.info[k].kappa), 0.2) << "interval " << k;
    EXPECT_TRUE(ht.info[k].hurwitzScaled) << "interval " << k;
    for (int s = 0; s <= 5; ++s)
      EXPECT_TRUE(isPositiveDefinite<2>(ht.tube.Q(k * 5 + s))) << k << " " << s;
  }
  HeuristicOptions capped;
  capped.lambdaMax = capped.kappaMax = 1.0;  // shift >= 1: never below the mode's rate
  EXPECT_EQ(buildHeuristicTube(dyn, x0, 1e-4, 10, 0.5, 5, centre, capped).status,
            HeuristicStatus::RiccatiFailed);
}
