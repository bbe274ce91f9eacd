// The structured tube Jacobian (tube/tube_jacobian.hpp) against the reference: one dual
// number with nz + nv directions over TubeDynamics::rhs (the definition of the Jacobian),
// and against central finite differences; for the quadrotor (all bounder forms) and for a
// small toy model with a nonlinear, w-dependent f and a dense toy bounder.
#include "tubempc/tube/tube_jacobian.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "alloc_counter.hpp"
#include "quadrotor/bounder.hpp"
#include "quadrotor/settings.hpp"
#include "support/quadrotor_instances.hpp"  // the shared instances
#include "test_util.hpp"
#include "tubempc/tube/auto_bounder.hpp"

using namespace tubempc;

namespace {

// A 3-state input-affine toy: nonlinear in x and in w, mixed x-w terms.
class Toy {
 public:
  static constexpr int nx = 3, nu = 2, nw = 2;
  static constexpr const char* kName = "toy";
  Toy() {
    sys_.G << 0.0, 0.0, 1.0, 0.0, 0.5, -1.0;
    sys_.W.q << 0.1, -0.2;
    sys_.W.Q << 0.04, 0.005, 0.005, 0.01;
  }
  template <class T>
  void f(const Vec<nx, T>& x, const Vec<nw, T>& w, Vec<nx, T>& out) const {
    using std::cos, std::exp, std::sin, std::tanh;
    out(0) = x(1) + sin(x(0)) * w(0);
    out(1) = -x(0) * x(0) * x(0) + x(1) * x(2) + cos(x(2)) * w(1);
    out(2) = -x(2) + tanh(x(0) * w(0)) + w(1) * w(1) + exp(0.1 * x(1));
  }
  const SystemData<nx, nu, nw>& system() const { return sys_; }

 private:
  SystemData<nx, nu, nw> sys_;
};
static_assert(InputAffineModel<Toy>);

// Not a rigorous bounder: a dense Omega depending on q and on diagonal and off-diagonal
// entries of Q, with a validity domain, only to exercise the derivative code.
struct ToyBounder {
  const char* name() const { return "toy"; }
  template <class T>
  bool omega(const Vec<3, T>& q, const Mat<3, 3, T>& Q, Mat<3, 3, T>& Om) const {
    using std::sin, std::sqrt;
    if (!(Q(0, 0) < 1.0)) return false;
    const T s = Q(0, 1) * Q(0, 1) + sqrt(Q(2, 2)) * q(0) * q(0);
    Vec<3, T> u;
    u(0) = q(0) * Q(1, 2);
    u(1) = sin(q(1));
    u(2) = Q(0, 0) / (1.0 + q(2) * q(2));
    Om = u * u.transpose();
    for (int i = 0; i < 3; ++i) Om(i, i) += s;
    return true;
  }
};
static_assert(NonlinearityBounder<ToyBounder, Toy>);

using QuadDyn = TubeDynamics<Quadrotor, QuadrotorBounder>;
using ToyDyn = TubeDynamics<Toy, ToyBounder>;

// The reference: Dual<double, nz + nv> over the whole right-hand side.
template <class Dyn>
bool referenceJacobian(const Dyn& dyn, const Vec<Dyn::nz>& z, const Vec<Dyn::nv>& v,
                       Vec<Dyn::nz>& zdot, Eigen::MatrixXd& J) {
  constexpr int nz = Dyn::nz, nv = Dyn::nv;
  using D = Dual<double, nz + nv>;
  Vec<nz, D> zd, out;
  Vec<nv, D> vd;
  for (int i = 0; i < nz; ++i) zd(i) = D::variable(z(i), i);
  for (int i = 0; i < nv; ++i) vd(i) = D::variable(v(i), nz + i);
  if (!dyn.template rhs<D>(zd, vd, out)) return false;
  J.resize(nz, nz + nv);
  for (int i = 0; i < nz; ++i) {
    zdot(i) = out(i).v;
    for (int j = 0; j < nz + nv; ++j) J(i, j) = out(i).d[j];
  }
  return true;
}

// Largest column-relative difference: max_j |A_j - B_j|_inf / max(|B_j|_inf, floor).
double columnRelErr(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double floor = 1e-300) {
  double e = 0;
  for (Eigen::Index j = 0; j < B.cols(); ++j) {
    const double s = std::max(B.col(j).cwiseAbs().maxCoeff(), floor);
    e = std::max(e, (A.col(j) - B.col(j)).cwiseAbs().maxCoeff() / s);
  }
  return e;
}

template <class Dyn>
void expectMatchesReference(const Dyn& dyn, const Vec<Dyn::nz>& z, const Vec<Dyn::nv>& v,
                            double tol = 1e-12) {
  constexpr int nz = Dyn::nz, nv = Dyn::nv;
  TubeJacobian<Dyn> jac(dyn);
  Vec<nz> zdRef, zd;
  Eigen::MatrixXd Jref, J = Eigen::MatrixXd::Constant(nz, nz + nv, 12345.0);
  ASSERT_TRUE(referenceJacobian(dyn, z, v, zdRef, Jref));
  ASSERT_TRUE(jac.eval(z, v, zd, J));
  Vec<nz> zdPlain;
  ASSERT_TRUE(dyn.template rhs<double>(z, v, zdPlain));
  EXPECT_EQ(zd, zdPlain);  // bitwise: one function with or without the Jacobian
  EXPECT_LT((zd - zdRef).cwiseAbs().maxCoeff(), 1e-14 * (1 + zdRef.cwiseAbs().maxCoeff()));
  EXPECT_LT(columnRelErr(J, Jref), tol);
  // Structural zeros of the reference are (numerically) zeros here too.
  const double scale = Jref.cwiseAbs().maxCoeff();
  for (int i = 0; i < nz; ++i)
    for (int j = 0; j < nz + nv; ++j)
      if (Jref(i, j) == 0.0) {
        EXPECT_LE(std::abs(J(i, j)), 1e-14 * scale) << i << "," << j;
      }
}

template <class Dyn>
void expectMatchesFiniteDifferences(const Dyn& dyn, const Vec<Dyn::nz>& z, const Vec<Dyn::nv>& v) {
  constexpr int nz = Dyn::nz, nv = Dyn::nv;
  TubeJacobian<Dyn> jac(dyn);
  Vec<nz> zd;
  Eigen::MatrixXd J(nz, nz + nv);
  ASSERT_TRUE(jac.eval(z, v, zd, J));
  Eigen::VectorXd zv(nz + nv);
  zv << z, v;
  auto F = [&](const Eigen::VectorXd& x) {
    Vec<nz> r;
    EXPECT_TRUE(dyn.template rhs<double>(Vec<nz>(x.head<nz>()), Vec<nv>(x.tail<nv>()), r));
    return Eigen::VectorXd(r);
  };
  const Eigen::MatrixXd Jfd = tubempc::testing::fdJacobian(F, zv, 1e-6);
  const double rel = (J - Jfd).cwiseAbs().maxCoeff() / std::max(1.0, Jfd.cwiseAbs().maxCoeff());
  EXPECT_LT(rel, 1e-6);
}

struct QuadPoints {
  Quadrotor m;
  std::mt19937_64 rng{11};
  using Layout = QuadDyn::Layout;

  // Random centre with tilted angles, SPD shape, random gains and multipliers.
  void random(Vec<QuadDyn::nz>& z, Vec<QuadDyn::nv>& v, double tilt = 0.8) {
    std::uniform_real_distribution<double> u(-1, 1);
    Vec<10> q;
    for (int i = 0; i < 10; ++i) q(i) = 2.0 * u(rng);
    q(6) = tilt * u(rng);
    q(7) = tilt * u(rng);
    const Mat<10, 10> Q = tubempc::testing::randomSpd<10>(rng, 1e-5, 2e-2);
    Mat<3, 10> K;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 10; ++j) K(i, j) = 3.0 * u(rng);
    z = Layout::packState(q, Q);
    v = Layout::packControls(1.0 + 0.9 * u(rng), 3.0 + 2.5 * u(rng),
                             Vec<3>(0.3 * u(rng), 0.3 * u(rng), 10.0 + u(rng)), K);
  }
};

struct ToyPoints {
  Toy m;
  ToyBounder b;
  ToyDyn dyn{m, b};
  std::mt19937_64 rng{3};
  using Layout = ToyDyn::Layout;
  void random(Vec<ToyDyn::nz>& z, Vec<ToyDyn::nv>& v) {
    std::uniform_real_distribution<double> u(-1, 1);
    Vec<3> q(u(rng), u(rng), u(rng));
    const Mat<3, 3> Q = tubempc::testing::randomSpd<3>(rng, 1e-3, 0.5);
    Mat<2, 3> K;
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 3; ++j) K(i, j) = 2.0 * u(rng);
    z = Layout::packState(q, Q);
    v = Layout::packControls(1.0 + 0.5 * u(rng), 2.0 + u(rng), Vec<2>(u(rng), u(rng)), K);
  }
};

}  // namespace

TEST(TubeJacobian, QuadrotorMatchesDualReference) {
  QuadPoints pts;
  for (auto form : {QuadrotorBounder::Form::Trace, QuadrotorBounder::Form::Volume,
                    QuadrotorBounder::Form::Printed}) {
    QuadrotorBounder b(pts.m, form);
    QuadDyn dyn(pts.m, b);
    for (int trial = 0; trial < 15; ++trial) {
      SCOPED_TRACE(std::string(b.name()) + " trial " + std::to_string(trial));
      Vec<QuadDyn::nz> z;
      Vec<QuadDyn::nv> v;
      pts.random(z, v);
      expectMatchesReference(dyn, z, v);
    }
  }
}

TEST(TubeJacobian, QuadrotorSpecialPoints) {
  // Level angles (the kink of |q_j| in the bounder), a diagonal shape, zero gains: many
  // derivatives vanish exactly at such points.
  QuadPoints pts;
  QuadrotorBounder b(pts.m);
  QuadDyn dyn(pts.m, b);
  using L = QuadDyn::Layout;
  const Mat<10, 10> Qdiag = (1e-3 * Vec<10>::LinSpaced(1.0, 2.0)).asDiagonal();
  const Vec<3> ux(0.0, 0.0, 10.0);
  for (double angle : {0.0, 1e-9, -0.3}) {
    SCOPED_TRACE(angle);
    Vec<10> q = Vec<10>::Zero();
    q(6) = angle;
    q(7) = -angle;
    expectMatchesReference(dyn, L::packState(q, Qdiag),
                           L::packControls(1.0, 2.0, ux, Mat<3, 10>::Zero().eval()));
    Vec<QuadDyn::nz> z;
    Vec<QuadDyn::nv> v;
    pts.random(z, v);
    z.head<10>() = q;
    expectMatchesReference(dyn, z, v);
  }
  // Q = 0: the bounder works at sqrt(0 + tiny).
  Vec<10> q = Vec<10>::Zero();
  q(6) = 0.2;
  expectMatchesReference(dyn, L::packState(q, Mat<10, 10>::Zero().eval()),
                         L::packControls(0.5, 4.0, ux, Mat<3, 10>::Constant(0.3).eval()));
}

TEST(TubeJacobian, QuadrotorMatchesFiniteDifferences) {
  QuadPoints pts;
  QuadrotorBounder b(pts.m);
  QuadDyn dyn(pts.m, b);
  for (int trial = 0; trial < 4; ++trial) {
    SCOPED_TRACE(trial);
    Vec<QuadDyn::nz> z;
    Vec<QuadDyn::nv> v;
    pts.random(z, v, 0.6);
    expectMatchesFiniteDifferences(dyn, z, v);
  }
}

TEST(TubeJacobian, ReturnsFalseWhereTheBounderIsInvalid) {
  QuadPoints pts;
  QuadrotorBounder b(pts.m);
  QuadDyn dyn(pts.m, b);
  TubeJacobian<QuadDyn> jac(dyn);
  Vec<QuadDyn::nz> z, zd;
  Vec<QuadDyn::nv> v;
  Eigen::MatrixXd J(QuadDyn::nz, QuadDyn::nz + QuadDyn::nv);
  pts.random(z, v);
  z(6) = 1.6;  // |q_7| + sqrt(Q_77) >= pi/2
  EXPECT_FALSE(dyn.rhs<double>(z, v, zd));
  EXPECT_FALSE(jac.eval(z, v, zd, J));
  pts.random(z, v);
  z(10 + symIndex(10, 7, 7)) = 4.0;  // sqrt(Q_88) = 2 > pi/2
  EXPECT_FALSE(dyn.rhs<double>(z, v, zd));
  EXPECT_FALSE(jac.eval(z, v, zd, J));

  ToyPoints toy;
  TubeJacobian<ToyDyn> tj(toy.dyn);
  Vec<ToyDyn::nz> tz, tzd;
  Vec<ToyDyn::nv> tv;
  Eigen::MatrixXd TJ(ToyDyn::nz, ToyDyn::nz + ToyDyn::nv);
  toy.random(tz, tv);
  tz(3) = 1.5;  // Q_11 >= 1
  EXPECT_FALSE(toy.dyn.rhs<double>(tz, tv, tzd));
  EXPECT_FALSE(tj.eval(tz, tv, tzd, TJ));
}

TEST(TubeJacobian, ToyModelMatchesDualReferenceAndFiniteDifferences) {
  ToyPoints toy;
  for (int trial = 0; trial < 30; ++trial) {
    SCOPED_TRACE(trial);
    Vec<ToyDyn::nz> z;
    Vec<ToyDyn::nv> v;
    toy.random(z, v);
    expectMatchesReference(toy.dyn, z, v);
    if (trial < 5) expectMatchesFiniteDifferences(toy.dyn, z, v);
  }
}

// Entries of J outside the pattern P that are nonzero (the pattern must cover them all).
int uncovered(const Eigen::MatrixXd& J, const Eigen::MatrixXd& P) {
  int n = 0;
  for (Eigen::Index i = 0; i < J.rows(); ++i)
    for (Eigen::Index j = 0; j < J.cols(); ++j) n += J(i, j) != 0.0 && P(i, j) == 0.0;
  return n;
}

TEST(TubeJacobian, SparsityCoversTheNonzerosAtEveryPoint) {
  // The pattern traced at one point covers the reference Jacobian's nonzeros at random
  // points and at the special ones (and the structured Jacobian's, which dynamics() returns).
  QuadPoints pts;
  for (auto form : {QuadrotorBounder::Form::Trace, QuadrotorBounder::Form::Volume,
                    QuadrotorBounder::Form::Printed}) {
    QuadrotorBounder b(pts.m, form);
    QuadDyn dyn(pts.m, b);
    TubeJacobian<QuadDyn> jac(dyn);
    const Eigen::MatrixXd P = jac.sparsity(QuadDyn::Layout::packState(
        Vec<10>::Zero().eval(), Mat<10, 10>(1e-4 * Mat<10, 10>::Identity())));
    EXPECT_LT(P.sum(), 0.25 * static_cast<double>(P.size()));  // it is sparse
    for (int trial = 0; trial < 10; ++trial) {
      Vec<QuadDyn::nz> z, zd;
      Vec<QuadDyn::nv> v;
      pts.random(z, v);
      if (trial == 0) z.head<10>().setZero();  // level angles: the kink of |q_j|
      Eigen::MatrixXd Jref, J(QuadDyn::nz, QuadDyn::nz + QuadDyn::nv);
      ASSERT_TRUE(referenceJacobian(dyn, z, v, zd, Jref));
      ASSERT_TRUE(jac.eval(z, v, zd, J));
      EXPECT_EQ(uncovered(Jref, P), 0) << b.name() << " trial " << trial;
      EXPECT_EQ(uncovered(J, P), 0) << b.name() << " trial " << trial;
      if (trial == 1) {
        // The check can fail: without any one of the entries the pattern does not cover J.
        for (int e = 0; e < 3; ++e) {
          Eigen::Index i = 0, j = 0;
          (Jref.array() != 0.0).cast<double>().matrix().cwiseProduct(P).maxCoeff(&i, &j);
          if (e == 1) i = 0, j = 3;    // dq1'/dq4 = 1: a centre-row entry
          if (e == 2) i = 10, j = 13;  // dQ'_11/dQ_14 = 2: a shape entry
          ASSERT_NE(Jref(i, j), 0.0);
          Eigen::MatrixXd Pm = P;
          Pm(i, j) = 0.0;
          EXPECT_GE(uncovered(Jref, Pm), 1);
        }
      }
    }
  }
  ToyPoints toy;
  TubeJacobian<ToyDyn> tj(toy.dyn);
  Vec<ToyDyn::nz> tz, tzd;
  Vec<ToyDyn::nv> tv;
  toy.random(tz, tv);
  const Eigen::MatrixXd P = tj.sparsity(tz);
  for (int trial = 0; trial < 10; ++trial) {
    toy.random(tz, tv);
    Eigen::MatrixXd Jref;
    ASSERT_TRUE(referenceJacobian(toy.dyn, tz, tv, tzd, Jref));
    EXPECT_EQ(uncovered(Jref, P), 0) << "toy trial " << trial;
  }
}

TEST(TubeJacobian, TubeOcpSparsityCoversItsDynamics) {
  // TubeOcp::dynamicsSparsity() (for the RTI's sparse sensitivities) against dynamics()' J
  // at sample points.
  QuadPoints pts;
  QuadDyn dyn(pts.m, QuadrotorBounder(pts.m));
  const TubeOcp<QuadDyn> ocp(dyn, quadrotorTubeSettings(pts.m));
  const MatXX& P = ocp.dynamicsSparsity();
  ASSERT_EQ(P.rows(), QuadDyn::nz);
  ASSERT_EQ(P.cols(), QuadDyn::nz + QuadDyn::nv);
  EXPECT_TRUE(((P.array() == 0.0) || (P.array() == 1.0)).all());
  for (int trial = 0; trial < 10; ++trial) {
    Vec<QuadDyn::nz> z;
    Vec<QuadDyn::nv> v;
    pts.random(z, v);
    VecX zdot;
    MatXX J;
    ASSERT_TRUE(ocp.dynamics(VecX(z), VecX(v), zdot, &J));
    EXPECT_EQ(uncovered(J, P), 0) << trial;
  }
  std::printf("tube Jacobian pattern: %d of %d entries\n", static_cast<int>(P.sum()),
              static_cast<int>(P.size()));
}

TEST(TubeJacobian, WritesIntoABlockOfALargerMatrix) {
  QuadPoints pts;
  QuadrotorBounder b(pts.m);
  QuadDyn dyn(pts.m, b);
  TubeJacobian<QuadDyn> jac(dyn);
  constexpr int nz = QuadDyn::nz, nv = QuadDyn::nv;
  Vec<nz> z, zd, zd2;
  Vec<nv> v;
  pts.random(z, v);
  Eigen::MatrixXd big = Eigen::MatrixXd::Constant(nz + 7, nz + nv + 5, -7.0);
  Eigen::MatrixXd J(nz, nz + nv);
  ASSERT_TRUE(jac.eval(z, v, zd, big.block(3, 2, nz, nz + nv)));
  ASSERT_TRUE(jac.eval(z, v, zd2, J));
  EXPECT_EQ(big.block(3, 2, nz, nz + nv), J);
  EXPECT_EQ(zd, zd2);
  Eigen::MatrixXd rest = big;
  rest.block(3, 2, nz, nz + nv).setConstant(-7.0);
  EXPECT_EQ(rest, Eigen::MatrixXd::Constant(nz + 7, nz + nv + 5, -7.0));
}

TEST(TubeJacobian, EvalDoesNotAllocate) {
  QuadPoints pts;
  QuadrotorBounder b(pts.m);
  QuadDyn dyn(pts.m, b);
  TubeJacobian<QuadDyn> jac(dyn);
  Vec<QuadDyn::nz> z, zd;
  Vec<QuadDyn::nv> v;
  pts.random(z, v);
  Eigen::MatrixXd J(QuadDyn::nz, QuadDyn::nz + QuadDyn::nv);
  ToyPoints toy;
  TubeJacobian<ToyDyn> tj(toy.dyn);
  Vec<ToyDyn::nz> tz, tzd;
  Vec<ToyDyn::nv> tv;
  toy.random(tz, tv);
  Eigen::MatrixXd TJ(ToyDyn::nz, ToyDyn::nz + ToyDyn::nv);
  tubempc::testing::AllocationScope scope;
  bool ok = true;
  for (int i = 0; i < 10; ++i) {
    ok = jac.eval(z, v, zd, J) && ok;
    ok = tj.eval(tz, tv, tzd, TJ) && ok;
  }
  EXPECT_EQ(scope.heapCalls(), 0u);
  EXPECT_TRUE(ok);
}

// A bounder of fixed dependence is traced once (FixedDependenceBounder), the automatic bounder's
// Omega comes from its dual pass (DualValuedBounder): the same bounder behind a wrapper that
// declares neither is traced at every call, with Omega from the tracer. Both must give the same
// zdot and J, bit for bit, at every point: the fixed directions are the traced ones.
namespace {
template <class B>
struct TracedEveryCall {
  B b;
  const char* name() const { return b.name(); }
  template <class T>
  bool omega(const Vec<10, T>& q, const Mat<10, 10, T>& Q, Mat<10, 10, T>& Om) const {
    return b.template omega<T>(q, Q, Om);
  }
};

template <class Fixed, class Traced>
void expectSameJacobian(const Fixed& fixedDyn, const Traced& tracedDyn, QuadPoints& pts,
                        int trials) {
  static_assert(FixedDependenceBounder<std::decay_t<decltype(fixedDyn.bounder())>>);
  static_assert(!FixedDependenceBounder<std::decay_t<decltype(tracedDyn.bounder())>>);
  TubeJacobian<Fixed> fj(fixedDyn);
  TubeJacobian<Traced> tj(tracedDyn);
  constexpr int nz = Fixed::nz, nv = Fixed::nv;
  int evaluated = 0;
  for (int trial = 0; trial < trials; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    Vec<nz> z, zf, zt;
    Vec<nv> v;
    pts.random(z, v, trial % 3 == 0 ? 0.0 : 0.8);  // level angles: the kink of |q_j|
    Eigen::MatrixXd Jf(nz, nz + nv), Jt(nz, nz + nv);
    const bool okf = fj.eval(z, v, zf, Jf), okt = tj.eval(z, v, zt, Jt);
    ASSERT_EQ(okf, okt);
    if (!okf) continue;
    ++evaluated;
    EXPECT_EQ(zf, zt);
    EXPECT_EQ(Jf, Jt);
  }
  EXPECT_GE(2 * evaluated, trials);  // most points inside the bounders' domain
}
}  // namespace

TEST(TubeJacobian, FixedBounderPatternsGiveTheTracedJacobianBitForBit) {
  QuadPoints pts;
  for (auto form : {QuadrotorBounder::Form::Trace, QuadrotorBounder::Form::Volume,
                    QuadrotorBounder::Form::Printed}) {
    SCOPED_TRACE(QuadrotorBounder::formName(form));
    QuadrotorBounder b(pts.m, form);
    TubeDynamics<Quadrotor, QuadrotorBounder> fixedDyn(pts.m, b);
    TubeDynamics<Quadrotor, TracedEveryCall<QuadrotorBounder>> tracedDyn(
        pts.m, TracedEveryCall<QuadrotorBounder>{QuadrotorBounder(pts.m, form)});
    expectSameJacobian(fixedDyn, tracedDyn, pts, 12);
  }
  AutoBounderOptions opt;
  opt.domainLimits = {{6, 1.3}, {7, 1.3}};
  TubeDynamics<Quadrotor, AutoBounder<Quadrotor>> fixedDyn(pts.m,
                                                           AutoBounder<Quadrotor>(pts.m, opt));
  TubeDynamics<Quadrotor, TracedEveryCall<AutoBounder<Quadrotor>>> tracedDyn(
      pts.m, TracedEveryCall<AutoBounder<Quadrotor>>{AutoBounder<Quadrotor>(pts.m, opt)});
  expectSameJacobian(fixedDyn, tracedDyn, pts, 6);
}

TEST(TubeJacobian, TubeOcpDynamicsAcceptsAFiniteJacobianWhoseSumOverflows) {
  // dynamics() tests J by its sum first (finite sum: finite entries) and entry by entry only
  // where the sum is not finite: huge but finite gains make the sum overflow, not the entries.
  QuadPoints pts;
  QuadDyn dyn(pts.m, QuadrotorBounder(pts.m));
  const TubeOcp<QuadDyn> ocp(dyn, quadrotorTubeSettings(pts.m));
  Vec<QuadDyn::nz> z;
  Vec<QuadDyn::nv> v;
  pts.random(z, v);
  // K_l = s_l 1e306 with s_l the sign of G's column sum: Acl = A - G K of one sign, no cancelling.
  const auto& G = pts.m.system().G;
  for (int l = 0; l < QuadDyn::nu; ++l)
    for (int j = 0; j < QuadDyn::nx; ++j)
      v(QuadDyn::Layout::kIndex(l, j)) = (G.col(l).sum() >= 0 ? 1e306 : -1e306);
  VecX zdot;
  MatXX J;
  const bool ok = ocp.dynamics(VecX(z), VecX(v), zdot, &J);
  EXPECT_FALSE(std::isfinite(J.sum()));
  EXPECT_EQ(ok, zdot.allFinite() && J.allFinite());
  EXPECT_TRUE(J.allFinite());
}
