// The automatic nonlinearity bounder (tube/auto_bounder.hpp, docs/bounder.md):
//   1. sampling validity: for the quadrotor and two generic models (a pendulum with sin/cos
//      and x_a sin(x_b), a CSTR with exp(-E/T) and a division), every linearisation remainder
//      sampled in E(q, Q) x E(q_w, Q_w) lies in E(0, Omega);
//   2. the same check catches a bounder that is not one (Lemma 1's printed form, a shrunk
//      Omega);
//   3. omega<Dual> derivatives agree with finite differences of omega<double>;
//   4. it runs through TubeDynamics / TubeJacobian (against the one-dual reference and finite
//      differences);
//   5. tightness against Lemma 1 (trace form) on the quadrotor;
//   6. omega<double> and the tube Jacobian allocate nothing.
#include "tubempc/tube/auto_bounder.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "quadrotor/bounder.hpp"
#include "quadtank/quadtank.hpp"
#include "test_util.hpp"
#include "tubempc/core/ellipsoid.hpp"
#include "tubempc/model/derivatives.hpp"
#include "tubempc/tube/tube_jacobian.hpp"

using namespace tubempc;

namespace {

// A cart-pendulum-like model: sin/cos of the angle, products x_a sin(x_b) and w cos(x_b).
class Pendulum {
 public:
  static constexpr int nx = 4, nu = 1, nw = 2;
  static constexpr const char* kName = "pendulum";
  Pendulum() {
    sys_.G(1, 0) = 1.0;
    sys_.G(3, 0) = 0.5;
    sys_.W.Q << 0.04, 0.0, 0.0, 0.01;
  }
  template <class T>
  void f(const Vec<nx, T>& x, const Vec<nw, T>& w, Vec<nx, T>& out) const {
    using std::cos, std::sin;
    out(0) = x(1);
    out(1) = -9.81 * sin(x(0)) - 0.2 * x(1) + x(3) * cos(x(0)) + w(0);
    out(2) = x(3);
    out(3) = -0.5 * x(3) + x(2) * sin(x(0)) + w(1) * cos(x(0));
  }
  const SystemData<nx, nu, nw>& system() const { return sys_; }

 private:
  SystemData<nx, nu, nw> sys_;
};
static_assert(InputAffineModel<Pendulum>);

// A continuous stirred-tank reactor: concentration x1 [mol/l], temperature x2 [K], an
// Arrhenius rate k0 exp(-E / x2) x1 (a division inside exp), the feed temperature disturbed
// by w1 and the rate by a relative w2.
class Cstr {
 public:
  static constexpr int nx = 2, nu = 1, nw = 2;
  static constexpr const char* kName = "cstr";
  Cstr() {
    sys_.G(1, 0) = 1.0;
    sys_.W.Q << 4.0, 0.0, 0.0, 0.0025;
  }
  template <class T>
  void f(const Vec<nx, T>& x, const Vec<nw, T>& w, Vec<nx, T>& out) const {
    using std::exp;
    const T rate = (1.0 + w(1)) * (7.2e10 * exp(-8750.0 / x(1)) * x(0));
    out(0) = (1.0 - x(0)) - rate;
    out(1) = (350.0 + w(0) - x(1)) + 209.0 * rate - 2.09 * (x(1) - 300.0);
  }
  const SystemData<nx, nu, nw>& system() const { return sys_; }

 private:
  SystemData<nx, nu, nw> sys_;
};
static_assert(InputAffineModel<Cstr>);

// A linear model: no nonlinear direction, Omega = 0.
class Linear {
 public:
  static constexpr int nx = 2, nu = 1, nw = 1;
  static constexpr const char* kName = "linear";
  Linear() {
    sys_.G(1, 0) = 1.0;
    sys_.W.Q(0, 0) = 0.1;
  }
  template <class T>
  void f(const Vec<nx, T>& x, const Vec<nw, T>& w, Vec<nx, T>& out) const {
    out(0) = x(1) + 2.0 * w(0);
    out(1) = -3.0 * x(0) - 0.5 * x(1) + 1.0;
  }
  const SystemData<nx, nu, nw>& system() const { return sys_; }

 private:
  SystemData<nx, nu, nw> sys_;
};

static_assert(NonlinearityBounder<AutoBounder<Quadrotor>, Quadrotor>);
static_assert(NonlinearityBounder<AutoBounder<Pendulum>, Pendulum>);
static_assert(NonlinearityBounder<AutoBounder<Cstr>, Cstr>);

AutoBounderOptions quadrotorOptions() {
  AutoBounderOptions o;
  o.domainLimits = {{6, 1.3}, {7, 1.3}};
  return o;
}
AutoBounderOptions pieces(int K) {
  AutoBounderOptions o;
  o.pieces = K;
  return o;
}

// A correlation-heavy random shape: S C S with standard deviations s and a random correlation
// matrix C (half of the time two directions almost perfectly correlated).
template <int N>
Mat<N, N> randomShape(std::mt19937_64& rng, const Vec<N>& s, int a = -1, int b = -1) {
  std::uniform_real_distribution<double> u(-1, 1);
  Mat<N, N> C = tubempc::testing::randomSpd<N>(rng, 1e-3, 1.0);
  if (a >= 0 && u(rng) > 0) {
    Vec<N> v = Vec<N>::Zero();
    v(a) = 1.0;
    v(b) = u(rng) > 0 ? 1.0 : -1.0;
    C += 1e3 * C.diagonal().maxCoeff() * v * v.transpose();
  }
  const Vec<N> d = C.diagonal().cwiseSqrt().cwiseInverse();
  C = d.asDiagonal() * C * d.asDiagonal();
  Mat<N, N> Q = s.asDiagonal() * C * s.asDiagonal();
  return 0.5 * (Q + Q.transpose());
}

// Random tube cross-sections in the region each model is used in.
struct QuadTubes {
  static void draw(std::mt19937_64& rng, Vec<10>& q, Mat<10, 10>& Q) {
    std::uniform_real_distribution<double> u(-1, 1), s(0.001, 0.3);
    for (int i = 0; i < 10; ++i) q(i) = u(rng);
    q(6) *= 0.4;
    q(7) *= 0.4;
    Vec<10> sd;
    for (int i = 0; i < 10; ++i) sd(i) = s(rng);
    Q = randomShape<10>(rng, sd, 6, 7);
  }
};
struct PendulumTubes {
  static void draw(std::mt19937_64& rng, Vec<4>& q, Mat<4, 4>& Q) {
    std::uniform_real_distribution<double> u(-1, 1), s(0.001, 0.3);
    q << 2.0 * u(rng), u(rng), u(rng), u(rng);
    Vec<4> sd(s(rng), s(rng), s(rng), s(rng));
    Q = randomShape<4>(rng, sd, 0, 2);
  }
};
struct CstrTubes {
  static void draw(std::mt19937_64& rng, Vec<2>& q, Mat<2, 2>& Q) {
    std::uniform_real_distribution<double> c(0.2, 0.9), t(330.0, 380.0), sc(0.001, 0.05),
        st(0.1, 5.0);
    q << c(rng), t(rng);
    Q = randomShape<2>(rng, Vec<2>(sc(rng), st(rng)), 0, 1);
  }
};

// The remainder n = f(xi, w) - f(q, q_w) - A (xi - q) - B (w - q_w), in long double so that
// its rounding error is far below the bounds it is compared with.
template <class M>
Vec<M::nx> remainder(const M& m, const Vec<M::nx>& q, const Vec<M::nx>& xi, const Vec<M::nw>& w) {
  using LD = long double;
  constexpr int nx = M::nx, nw = M::nw;
  const Vec<nx, LD> ql = q.template cast<LD>(), xl = xi.template cast<LD>();
  const Vec<nw, LD> qw = m.system().W.q.template cast<LD>(), wl = w.template cast<LD>();
  Mat<nx, nx, LD> A;
  Mat<nx, nw, LD> B;
  Vec<nx, LD> fq, fx;
  linearize(m, ql, qw, A, B, &fq);
  m.template f<LD>(xl, wl, fx);
  const Vec<nx, LD> n = fx - fq - A * (xl - ql) - B * (wl - qw);
  return n.template cast<double>();
}

// n^T Omega^+ n on the rows where Omega_ii > 0 (Omega is positive semidefinite, so a zero
// diagonal entry means a zero row); `zeroRows` gets the largest |n_i| on the other rows,
// relative to `scale`.
template <int N>
struct Ratio {
  Eigen::SelfAdjointEigenSolver<Mat<N, N>> es;
  std::array<bool, N> on{};
  explicit Ratio(const Mat<N, N>& Om) {
    Mat<N, N> S = Om;
    for (int i = 0; i < N; ++i) {
      on[i] = Om(i, i) > 0;
      if (!on[i]) {
        S.row(i).setZero();
        S.col(i).setZero();
      }
    }
    es.compute(S);
  }
  double operator()(const Vec<N>& n, double& zeroRows) const {
    Vec<N> m = n;
    for (int i = 0; i < N; ++i)
      if (!on[i]) {
        zeroRows = std::max(zeroRows, std::abs(n(i)));
        m(i) = 0;
      }
    const Vec<N> y = es.eigenvectors().transpose() * m;
    const double lmax = es.eigenvalues().cwiseAbs().maxCoeff();
    double r = 0;
    for (int k = 0; k < N; ++k) {
      const double l = es.eigenvalues()(k);
      if (l > 1e-14 * lmax)
        r += y(k) * y(k) / l;
      else if (std::abs(y(k)) > 0)
        r = INFINITY;  // outside a flat ellipsoid
    }
    return r;
  }
};

// Samples (xi, w) in E(q, Q) x E(q_w, Q_w): inside, on the boundary, and the extreme points
// of every coordinate of xi and of w (where a box bound is attained). Returns the largest
// ratio; `zeroRows` the largest remainder on rows where Omega vanishes.
template <class M>
double worstSample(const M& m, const Vec<M::nx>& q, const Mat<M::nx, M::nx>& Q,
                   const Mat<M::nx, M::nx>& Om, std::mt19937_64& rng, int samples,
                   double& zeroRows) {
  constexpr int nx = M::nx, nw = M::nw;
  const auto& W = m.system().W;
  const Mat<nx, nx> L = ellipsoidFactor<nx>(Q);
  const Mat<nw, nw> Lw = ellipsoidFactor<nw>(W.Q);
  const Ratio<nx> ratio(Om);
  std::uniform_int_distribution<int> pick(0, 2 * (nx + nw) - 1);
  double worst = 0;
  for (int s = 0; s < samples; ++s) {
    Vec<nx> xi = s % 3 == 0 ? sampleInside<nx>(q, L, rng) : sampleBoundary<nx>(q, L, rng);
    Vec<nw> w = s % 2 == 0 ? sampleInside<nw>(W.q, Lw, rng) : sampleBoundary<nw>(W.q, Lw, rng);
    if (s % 4 == 1) {  // an extreme point of one coordinate
      const int e = pick(rng), j = e / 2;
      const double sign = e % 2 ? 1.0 : -1.0;
      if (j < nx && Q(j, j) > 0) xi = q + sign * Q.col(j) / std::sqrt(Q(j, j));
      if (j >= nx && W.Q(j - nx, j - nx) > 0)
        w = W.q + sign * W.Q.col(j - nx) / std::sqrt(W.Q(j - nx, j - nx));
    }
    worst = std::max(worst, ratio(remainder(m, q, xi, w), zeroRows));
  }
  return worst;
}

struct Check {
  int tubes = 0, refused = 0;
  double worst = 0, zeroRows = 0;
};

// The sampling check over random tubes for a bounder (or any Omega function).
template <class M, class Tubes, class OmegaFn>
Check samplingCheck(const M& m, OmegaFn omega, int tubes, int samples, unsigned seed) {
  constexpr int nx = M::nx;
  std::mt19937_64 rng(seed);
  Check c;
  for (int t = 0; t < tubes; ++t) {
    Vec<nx> q;
    Mat<nx, nx> Q, Om;
    Tubes::draw(rng, q, Q);
    if (!omega(q, Q, Om)) {
      ++c.refused;
      continue;
    }
    ++c.tubes;
    c.worst = std::max(c.worst, worstSample(m, q, Q, Om, rng, samples, c.zeroRows));
  }
  return c;
}

template <class B>
auto omegaOf(const B& b) {
  return
      [&b](const auto& q, const auto& Q, auto& Om) { return b.template omega<double>(q, Q, Om); };
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Structure.

TEST(AutoBounder, FindsTheNonlinearDirectionsAndPairs) {
  const AutoBounder<Quadrotor> bq(Quadrotor{});
  ASSERT_EQ(bq.directionCount(), 2);  // x7, x8
  EXPECT_EQ(bq.direction(0), 6);
  EXPECT_EQ(bq.direction(1), 7);
  ASSERT_EQ(bq.pairCount(), 2);  // tan'' only: (x7, x7) in row 4, (x8, x8) in row 5
  EXPECT_EQ(bq.pair(0).j, 6);
  EXPECT_EQ(bq.pair(0).k, 6);
  EXPECT_EQ(bq.pair(0).rows.to_ulong(), 1u << 3);
  EXPECT_EQ(bq.pair(1).rows.to_ulong(), 1u << 4);
  EXPECT_EQ(bq.groupCount(), 1);  // they share no row: one evaluation per piece
  EXPECT_EQ(bq.evaluations(), 4);
  EXPECT_STREQ(bq.name(), "auto");

  // Pendulum: theta with itself, with x3, x4 and with w2 (index nx + 1 = 5).
  const AutoBounder<Pendulum> bp(Pendulum{});
  std::vector<std::pair<int, int>> pairs;
  for (int a = 0; a < bp.pairCount(); ++a) pairs.push_back({bp.pair(a).j, bp.pair(a).k});
  EXPECT_EQ(pairs, (std::vector<std::pair<int, int>>{{0, 0}, {0, 2}, {0, 3}, {0, 5}}));
  EXPECT_EQ(bp.directionCount(), 4);
  // (0,0); (0,2) with (0,3) (rows 4 and 2); (0,5) shares row 4 with (0,2).
  EXPECT_EQ(bp.groupCount(), 3);

  // CSTR: x1, x2 and the rate disturbance w2 (index 3), not the feed temperature w1.
  const AutoBounder<Cstr> bc(Cstr{});
  ASSERT_EQ(bc.directionCount(), 3);
  EXPECT_EQ(bc.direction(0), 0);
  EXPECT_EQ(bc.direction(1), 1);
  EXPECT_EQ(bc.direction(2), 3);
  EXPECT_EQ(bc.pairCount(), 4);  // (0,1), (0,3), (1,1), (1,3); not (0,0) nor (3,3)

  // A linear model: nothing to bound.
  const AutoBounder<Linear> bl(Linear{});
  EXPECT_EQ(bl.pairCount(), 0);
  Mat<2, 2> Om = Mat<2, 2>::Constant(7.0);
  EXPECT_TRUE(bl.omega<double>(Vec<2>(1.0, 2.0), Mat<2, 2>::Identity().eval(), Om));
  EXPECT_EQ(Om, (Mat<2, 2>::Zero()));

  EXPECT_THROW(AutoBounder<Quadrotor>(Quadrotor{}, pieces(0)), InvalidInput);
  EXPECT_THROW(AutoBounder<Quadrotor>(Quadrotor{}, pieces(17)), InvalidInput);
  AutoBounderOptions bad;
  bad.domainLimits = {{10, 1.0}};
  EXPECT_THROW(AutoBounder<Quadrotor>(Quadrotor{}, bad), InvalidInput);
  const AutoBounder<Quadrotor> bd(Quadrotor{}, quadrotorOptions());
  EXPECT_EQ(bd.domainLimits().size(), 2u);
}

TEST(AutoBounder, RefusesWhereAnEnclosureIsNotFinite) {
  const Quadrotor m;
  const AutoBounder<Quadrotor> b(m);
  Vec<10> q = Vec<10>::Zero();
  Mat<10, 10> Q = 1e-2 * Mat<10, 10>::Identity(), Om;
  EXPECT_TRUE(b.omega<double>(q, Q, Om));
  q(7) = 1.5;  // the box [1.4, 1.6] holds the pole of tan at pi/2
  EXPECT_FALSE(b.omega<double>(q, Q, Om));
  q(7) = 0.0;
  Q(6, 6) = -1e-3;  // not a shape
  EXPECT_FALSE(b.omega<double>(q, Q, Om));
  Q(6, 6) = 1e-2;
  q(6) = NAN;
  EXPECT_FALSE(b.omega<double>(q, Q, Om));
  q(6) = 0.0;
  q(0) = NAN;  // outside the nonlinear directions: f is not finite there either
  EXPECT_FALSE(b.omega<double>(q, Q, Om));

  const AutoBounder<Cstr> bc(Cstr{});
  Mat<2, 2> Qc, Omc;
  Qc << 1e-4, 0.0, 0.0, 4.0;
  EXPECT_TRUE(bc.omega<double>(Vec<2>(0.5, 350.0), Qc, Omc));
  Qc(1, 1) = 350.0 * 350.0 * 1.01;  // the temperature box reaches 0: -E / x2 has a pole
  EXPECT_FALSE(bc.omega<double>(Vec<2>(0.5, 350.0), Qc, Omc));
}

// ---------------------------------------------------------------------------------------------
// 1. Sampling validity, 2. the check can fail.

TEST(AutoBounder, QuadrotorRemainderLiesInOmega) {
  const Quadrotor m;
  const AutoBounder<Quadrotor> b(m);
  const Check c = samplingCheck<Quadrotor, QuadTubes>(m, omegaOf(b), 1500, 40, 11);
  std::printf("quadrotor: %d tubes (%d refused), worst ratio %.4f, zero rows %.2e\n", c.tubes,
              c.refused, c.worst, c.zeroRows);
  EXPECT_EQ(c.refused, 0);
  EXPECT_LE(c.worst, 1.0);
  EXPECT_GT(c.worst, 0.3);  // not vacuous
  EXPECT_LT(c.zeroRows, 1e-12);
}

TEST(AutoBounder, PendulumRemainderLiesInOmega) {
  const Pendulum m;
  const AutoBounder<Pendulum> b(m);
  const Check c = samplingCheck<Pendulum, PendulumTubes>(m, omegaOf(b), 1500, 40, 12);
  std::printf("pendulum: %d tubes (%d refused), worst ratio %.4f, zero rows %.2e\n", c.tubes,
              c.refused, c.worst, c.zeroRows);
  EXPECT_EQ(c.refused, 0);
  EXPECT_LE(c.worst, 1.0);
  EXPECT_GT(c.worst, 0.1);
  EXPECT_LT(c.zeroRows, 1e-12);
}

TEST(AutoBounder, CstrRemainderLiesInOmega) {
  const Cstr m;
  const AutoBounder<Cstr> b(m);
  const Check c = samplingCheck<Cstr, CstrTubes>(m, omegaOf(b), 1500, 40, 13);
  std::printf("cstr: %d tubes (%d refused), worst ratio %.4f, zero rows %.2e\n", c.tubes, c.refused,
              c.worst, c.zeroRows);
  EXPECT_EQ(c.refused, 0);
  EXPECT_LE(c.worst, 1.0);
  EXPECT_GT(c.worst, 0.1);
}

TEST(AutoBounder, EveryPieceCountIsABounder) {
  const Quadrotor m;
  const Pendulum p;
  for (int K : {1, 2, 3, 7}) {
    SCOPED_TRACE(K);
    const AutoBounder<Quadrotor> b(m, pieces(K));
    EXPECT_LE((samplingCheck<Quadrotor, QuadTubes>(m, omegaOf(b), 300, 30, 21).worst), 1.0);
    const AutoBounder<Pendulum> bp(p, pieces(K));
    EXPECT_LE((samplingCheck<Pendulum, PendulumTubes>(p, omegaOf(bp), 300, 30, 22).worst), 1.0);
  }
}

TEST(AutoBounder, TheCheckCatchesBoundersThatAreNone) {
  const Quadrotor m;
  // Lemma 1's printed form: the ellipse diag(om_i^2) is inscribed in the box (spec [fix]).
  const QuadrotorBounder printed(m, QuadrotorBounder::Form::Printed);
  const Check cp = samplingCheck<Quadrotor, QuadTubes>(m, omegaOf(printed), 500, 40, 11);
  std::printf("printed form: worst ratio %.4f\n", cp.worst);
  EXPECT_GT(cp.worst, 1.2);
  // A shrunk auto Omega, for each model.
  auto shrunk = [](const auto& b) {
    return [&b](const auto& q, const auto& Q, auto& Om) {
      const bool ok = b.template omega<double>(q, Q, Om);
      Om *= 0.2;
      return ok;
    };
  };
  const AutoBounder<Quadrotor> bq(m);
  EXPECT_GT((samplingCheck<Quadrotor, QuadTubes>(m, shrunk(bq), 300, 40, 11).worst), 1.0);
  const Pendulum p;
  const AutoBounder<Pendulum> bp(p);
  EXPECT_GT((samplingCheck<Pendulum, PendulumTubes>(p, shrunk(bp), 300, 40, 12).worst), 1.0);
  const Cstr c;
  const AutoBounder<Cstr> bc(c);
  EXPECT_GT((samplingCheck<Cstr, CstrTubes>(c, shrunk(bc), 300, 40, 13).worst), 1.0);
}

// ---------------------------------------------------------------------------------------------
// 3. Derivatives against finite differences.

namespace {

// omega<Dual> seeded along every entry of (q, vech Q) against central differences of
// omega<double>, entry by entry of Omega relative to the largest derivative of that entry.
template <class M, class Tubes, class Avoid>
void expectDerivativesMatch(const M& m, Avoid avoidKinks, unsigned seed, int points) {
  constexpr int nx = M::nx, nQ = symSize(nx), nb = nx + nQ;
  using D = Dual<double, nb>;
  const AutoBounder<M> b(m);
  std::mt19937_64 rng(seed);
  int tested = 0;
  for (int trial = 0; tested < points && trial < 100 * points; ++trial) {
    Vec<nx> q;
    Mat<nx, nx> Q;
    Tubes::draw(rng, q, Q);
    if (!avoidKinks(q, Q)) continue;
    ++tested;
    Vec<nx, D> qd;
    Mat<nx, nx, D> Qd, Omd;
    for (int i = 0; i < nx; ++i) qd(i) = D::variable(q(i), i);
    for (int i = 0; i < nx; ++i)
      for (int j = i; j < nx; ++j) {
        Qd(i, j) = D::variable(Q(i, j), nx + symIndex(nx, i, j));
        Qd(j, i) = Qd(i, j);
      }
    ASSERT_TRUE(b.template omega<D>(qd, Qd, Omd));
    Mat<nx, nx> Om;
    ASSERT_TRUE(b.template omega<double>(q, Q, Om));
    for (int i = 0; i < nx; ++i)
      for (int j = 0; j < nx; ++j) ASSERT_EQ(Omd(i, j).v, Om(i, j));  // bitwise the same values
    auto F = [&](const Eigen::VectorXd& z) {
      Vec<nx> qq = z.head<nx>();
      Mat<nx, nx> QQ;
      unpackSym<nx>(Vec<nQ>(z.tail<nQ>()), QQ);
      Mat<nx, nx> O;
      EXPECT_TRUE(b.template omega<double>(qq, QQ, O));
      return Eigen::VectorXd(O.diagonal());
    };
    Eigen::VectorXd z(nb);
    z << q, packSym<nx>(Q);
    // Steps relative to each entry (Q entries are small).
    Eigen::MatrixXd Jfd(nx, nb);
    for (int d = 0; d < nb; ++d) {
      const double h = 1e-6 * std::max(std::abs(z(d)), d < nx ? 1.0 : 1e-4);
      Eigen::VectorXd zp = z, zm = z;
      zp(d) += h;
      zm(d) -= h;
      Jfd.col(d) = (F(zp) - F(zm)) / (2 * h);
    }
    for (int i = 0; i < nx; ++i) {
      const double scale = Jfd.row(i).cwiseAbs().maxCoeff();
      for (int d = 0; d < nb; ++d) {
        const double ad = Omd(i, i).d[d];
        EXPECT_LE(std::abs(ad - Jfd(i, d)), 1e-5 * scale + 1e-300)
            << "Omega(" << i << "," << i << ") d/dz_" << d << ": dual " << ad << " fd " << Jfd(i, d)
            << " (trial " << trial << ")";
      }
      for (int j = 0; j < nx; ++j) {
        if (i == j) continue;
        for (int d = 0; d < nb; ++d) EXPECT_EQ(Omd(i, j).d[d], 0.0);
      }
    }
  }
  EXPECT_EQ(tested, points);
}

}  // namespace

TEST(AutoBounder, DerivativesMatchFiniteDifferences) {
  // Away from the kinks: the boxes of x7, x8 do not reach 0 (where the sign of tan changes).
  expectDerivativesMatch<Quadrotor, QuadTubes>(
      Quadrotor{},
      [](const Vec<10>& q, const Mat<10, 10>& Q) {
        for (int j : {6, 7})
          if (!(std::abs(q(j)) > std::sqrt(Q(j, j)) + 0.02)) return false;
        return true;
      },
      31, 20);
  // Angle boxes inside (0, pi/2) (no extremum of sin, cos), x3, x4 boxes away from 0.
  expectDerivativesMatch<Pendulum, PendulumTubes>(
      Pendulum{},
      [](const Vec<4>& q, const Mat<4, 4>& Q) {
        const double r0 = std::sqrt(Q(0, 0));
        if (!(q(0) - r0 > 0.05 && q(0) + r0 < 1.5)) return false;
        for (int j : {2, 3})
          if (!(std::abs(q(j)) > std::sqrt(Q(j, j)) + 0.02)) return false;
        return true;
      },
      32, 20);
  expectDerivativesMatch<Cstr, CstrTubes>(
      Cstr{}, [](const Vec<2>&, const Mat<2, 2>&) { return true; }, 33, 20);
}

// ---------------------------------------------------------------------------------------------
// 4. Through TubeDynamics and TubeJacobian (as tests/tube/tube_jacobian_test.cpp does).

namespace {

using QuadAuto = TubeDynamics<Quadrotor, AutoBounder<Quadrotor>>;
using PendAuto = TubeDynamics<Pendulum, AutoBounder<Pendulum>>;

// The reference: the definition of the Jacobian, one dual direction per column over
// TubeDynamics::rhs (Dual<double, 1>: cheap to compile, exact like one wide dual).
template <class Dyn>
bool referenceJacobian(const Dyn& dyn, const Vec<Dyn::nz>& z, const Vec<Dyn::nv>& v,
                       Vec<Dyn::nz>& zdot, Eigen::MatrixXd& J) {
  constexpr int nz = Dyn::nz, nv = Dyn::nv;
  using D = Dual<double, 1>;
  J.resize(nz, nz + nv);
  for (int c = 0; c < nz + nv; ++c) {
    Vec<nz, D> zd, out;
    Vec<nv, D> vd;
    for (int i = 0; i < nz; ++i) zd(i) = D(z(i));
    for (int i = 0; i < nv; ++i) vd(i) = D(v(i));
    if (c < nz)
      zd(c).d[0] = 1.0;
    else
      vd(c - nz).d[0] = 1.0;
    if (!dyn.template rhs<D>(zd, vd, out)) return false;
    for (int i = 0; i < nz; ++i) {
      zdot(i) = out(i).v;
      J(i, c) = out(i).d[0];
    }
  }
  return true;
}

double columnRelErr(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
  double e = 0;
  for (Eigen::Index j = 0; j < B.cols(); ++j) {
    const double s = std::max(B.col(j).cwiseAbs().maxCoeff(), 1e-300);
    e = std::max(e, (A.col(j) - B.col(j)).cwiseAbs().maxCoeff() / s);
  }
  return e;
}

// The structured Jacobian against the reference and (withFd) finite differences.
template <class Dyn>
void expectJacobianMatches(const Dyn& dyn, const Vec<Dyn::nz>& z, const Vec<Dyn::nv>& v,
                           bool withFd) {
  constexpr int nz = Dyn::nz, nv = Dyn::nv;
  TubeJacobian<Dyn> jac(dyn);
  Vec<nz> zd, zdPlain;
  Eigen::MatrixXd J = Eigen::MatrixXd::Constant(nz, nz + nv, 12345.0);
  ASSERT_TRUE(jac.eval(z, v, zd, J));
  ASSERT_TRUE(dyn.template rhs<double>(z, v, zdPlain));
  EXPECT_EQ(zd, zdPlain);  // bitwise: one function with or without the Jacobian
  Vec<nz> zdRef;
  Eigen::MatrixXd Jref;
  ASSERT_TRUE(referenceJacobian(dyn, z, v, zdRef, Jref));
  EXPECT_LT((zd - zdRef).cwiseAbs().maxCoeff(), 1e-14 * (1 + zdRef.cwiseAbs().maxCoeff()));
  EXPECT_LT(columnRelErr(J, Jref), 1e-12);
  if (!withFd) return;
  Eigen::VectorXd zv(nz + nv);
  zv << z, v;
  auto F = [&](const Eigen::VectorXd& x) {
    Vec<nz> r;
    EXPECT_TRUE(dyn.template rhs<double>(Vec<nz>(x.head<nz>()), Vec<nv>(x.tail<nv>()), r));
    return Eigen::VectorXd(r);
  };
  const Eigen::MatrixXd Jfd = tubempc::testing::fdJacobian(F, zv, 1e-6);
  EXPECT_LT((J - Jfd).cwiseAbs().maxCoeff() / std::max(1.0, Jfd.cwiseAbs().maxCoeff()), 1e-6);
}

template <class Dyn, class Tubes>
void randomTubePoint(std::mt19937_64& rng, Vec<Dyn::nz>& z, Vec<Dyn::nv>& v) {
  constexpr int nx = Dyn::nx, nu = Dyn::nu;
  std::uniform_real_distribution<double> u(-1, 1);
  Vec<nx> q;
  Mat<nx, nx> Q;
  Tubes::draw(rng, q, Q);
  Q *= 0.25;  // keep the quadrotor's boxes off the kinks at 0 more often
  Mat<nu, nx> K;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nx; ++j) K(i, j) = 3.0 * u(rng);
  Vec<nu> ux;
  for (int i = 0; i < nu; ++i) ux(i) = u(rng);
  z = Dyn::Layout::packState(q, Q);
  v = Dyn::Layout::packControls(1.0 + 0.9 * u(rng), 3.0 + 2.5 * u(rng), ux, K);
}

}  // namespace

TEST(AutoBounder, TubeJacobianMatchesReferenceAndFiniteDifferences) {
  const Quadrotor m;
  const QuadAuto dyn(m, AutoBounder<Quadrotor>(m, quadrotorOptions()));
  std::mt19937_64 rng(41);
  for (int trial = 0, fd = 0; trial < 12; ++trial) {
    SCOPED_TRACE(trial);
    Vec<QuadAuto::nz> z;
    Vec<QuadAuto::nv> v;
    randomTubePoint<QuadAuto, QuadTubes>(rng, z, v);
    Mat<10, 10> Q;
    unpackSym<10>(Vec<QuadAuto::nQ>(z.tail<QuadAuto::nQ>()), Q);
    bool offKinks = true;
    for (int j : {6, 7}) offKinks = offKinks && std::abs(z(j)) > std::sqrt(Q(j, j)) + 0.02;
    const bool withFd = offKinks && fd < 4;
    fd += withFd;
    expectJacobianMatches(dyn, z, v, withFd);
  }
  // Q = 0 (the bounder works at sqrt(0 + tiny)) and level angles (a kink: the reference and
  // the structured Jacobian take the same branch).
  using L = QuadAuto::Layout;
  Vec<10> q = Vec<10>::Zero();
  q(6) = 0.2;
  const Vec<3> ux(0.0, 0.0, 10.0);
  expectJacobianMatches(dyn, L::packState(q, Mat<10, 10>::Zero().eval()),
                        L::packControls(0.5, 4.0, ux, Mat<3, 10>::Constant(0.3).eval()), false);
  q(6) = 0.0;
  expectJacobianMatches(dyn, L::packState(q, (1e-3 * Mat<10, 10>::Identity()).eval()),
                        L::packControls(0.5, 4.0, ux, Mat<3, 10>::Constant(0.3).eval()), false);

  const Pendulum p;
  const PendAuto pdyn(p, AutoBounder<Pendulum>(p));
  for (int trial = 0; trial < 10; ++trial) {
    SCOPED_TRACE(trial);
    Vec<PendAuto::nz> z;
    Vec<PendAuto::nv> v;
    randomTubePoint<PendAuto, PendulumTubes>(rng, z, v);
    expectJacobianMatches(pdyn, z, v, false);
  }
}

// ---------------------------------------------------------------------------------------------
// 5. Tightness against Lemma 1.

TEST(AutoBounder, TightnessAgainstLemma1OnTheQuadrotor) {
  // trace(Omega_auto) / trace(Omega_Lemma1, trace form) over the region the controller uses:
  // |q7|, |q8| <= 0.4, sqrt(Q_jj) <= 0.3. Lemma 1 is the exact bound of the scalar remainder,
  // so the ratio is >= 1 up to rounding; the figures go into docs/bounder.md.
  const Quadrotor m;
  const QuadrotorBounder lemma(m, QuadrotorBounder::Form::Trace);
  for (int K : {1, 2, 4, 8}) {
    const AutoBounder<Quadrotor> b(m, pieces(K));
    std::mt19937_64 rng(51);
    std::vector<double> ratio;
    for (int t = 0; t < 1000; ++t) {
      Vec<10> q;
      Mat<10, 10> Q, Oa, Ol;
      QuadTubes::draw(rng, q, Q);
      ASSERT_TRUE(b.omega<double>(q, Q, Oa));
      ASSERT_TRUE(lemma.omega<double>(q, Q, Ol));
      ratio.push_back(Oa.trace() / Ol.trace());
    }
    std::sort(ratio.begin(), ratio.end());
    const double med = ratio[500], p90 = ratio[900], mx = ratio.back(), mn = ratio.front();
    std::printf("pieces %d: trace ratio auto / Lemma 1: min %.3f median %.3f p90 %.3f max %.3f\n",
                K, mn, med, p90, mx);
    EXPECT_TRUE(std::isfinite(mx));
    EXPECT_GE(mn, 1.0 - 1e-9);  // Lemma 1 is exact for the scalar remainder
    if (K == 4) {
      EXPECT_LE(mx, 2.1);  // measured 1.90 (median 1.28, p90 1.47)
    }
    if (K == 1) {
      EXPECT_LE(mx, 10.0);  // measured 9.13: the factor 3 of tan at q = 0, squared
    }
  }
}

// ---------------------------------------------------------------------------------------------
// 6. No allocation.

TEST(AutoBounder, OmegaAndTheTubeJacobianDoNotAllocate) {
  const Quadrotor m;
  const AutoBounder<Quadrotor> b(m, quadrotorOptions());
  const QuadAuto dyn(m, b);
  const TubeJacobian<QuadAuto> jac(dyn);
  std::mt19937_64 rng(61);
  Vec<10> q;
  Mat<10, 10> Q, Om;
  QuadTubes::draw(rng, q, Q);
  Vec<QuadAuto::nz> z, zd;
  Vec<QuadAuto::nv> v;
  randomTubePoint<QuadAuto, QuadTubes>(rng, z, v);
  Eigen::MatrixXd J(QuadAuto::nz, QuadAuto::nz + QuadAuto::nv);
  const Cstr c;
  const AutoBounder<Cstr> bc(c);
  Mat<2, 2> Qc = 1e-2 * Mat<2, 2>::Identity(), Omc;
  bool ok = true;
  tubempc::testing::AllocationScope scope;
  for (int i = 0; i < 10; ++i) {
    ok = b.omega<double>(q, Q, Om) && ok;
    ok = jac.eval(z, v, zd, J) && ok;
    ok = bc.omega<double>(Vec<2>(0.5, 350.0), Qc, Omc) && ok;
  }
  EXPECT_EQ(scope.heapCalls(), 0u);
  EXPECT_TRUE(ok);
}

// The cost of one omega<double> and one tube Jacobian, printed for docs/bounder.md.
TEST(AutoBounder, PrintsItsCost) {
  const Quadrotor m;
  const AutoBounder<Quadrotor> b(m, quadrotorOptions());
  const QuadrotorBounder lemma(m);
  std::mt19937_64 rng(71);
  Vec<10> q;
  Mat<10, 10> Q, Om;
  QuadTubes::draw(rng, q, Q);
  auto time = [](auto&& fn, int n) {  // best of 5 repetitions, in microseconds per call
    double best = INFINITY;
    for (int rep = 0; rep < 5; ++rep) {
      const auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; i < n; ++i) fn();
      const std::chrono::duration<double, std::micro> dt = std::chrono::steady_clock::now() - t0;
      best = std::min(best, dt.count() / n);
    }
    return best;
  };
  double sink = 0;
  const double ta = time(
      [&] {
        b.omega<double>(q, Q, Om);
        sink += Om(3, 3);
      },
      1000);
  const double tl = time(
      [&] {
        lemma.omega<double>(q, Q, Om);
        sink += Om(3, 3);
      },
      1000);
  const QuadAuto dyn(m, b);
  const TubeJacobian<QuadAuto> jac(dyn);
  const TubeDynamics<Quadrotor, QuadrotorBounder> dynl(m, lemma);
  const TubeJacobian<TubeDynamics<Quadrotor, QuadrotorBounder>> jacl(dynl);
  Vec<QuadAuto::nz> z, zd;
  Vec<QuadAuto::nv> v;
  randomTubePoint<QuadAuto, QuadTubes>(rng, z, v);
  Eigen::MatrixXd J(QuadAuto::nz, QuadAuto::nz + QuadAuto::nv);
  const double tj = time(
      [&] {
        jac.eval(z, v, zd, J);
        sink += J(20, 6);
      },
      100);
  const double tjl = time(
      [&] {
        jacl.eval(z, v, zd, J);
        sink += J(20, 6);
      },
      100);
  std::printf(
      "omega<double>: auto %.3f us, Lemma 1 %.3f us; tube Jacobian: auto %.2f us, Lemma 1 %.2f "
      "us (%g)\n",
      ta, tl, tj, tjl, sink > 0 ? 1.0 : 0.0);
  for (int K : {1, 2, 4, 8}) {
    const AutoBounder<Quadrotor> bk(m, pieces(K));
    const double t = time(
        [&] {
          bk.omega<double>(q, Q, Om);
          sink += Om(3, 3);
        },
        1000);
    std::printf("pieces %d: omega<double> %.3f us\n", K, t);
  }
  EXPECT_TRUE(std::isfinite(sink));
}

// ---------------------------------------------------------------------------------------------
// The generic interval type: its value part is the double interval's, bitwise, and its
// derivative part the derivative of the end point it selected.

TEST(BasicInterval, DualEndsCarryTheDoubleValuesAndTheirDerivatives) {
  using D = Dual<double, 1>;
  using DI = BasicInterval<D>;
  std::mt19937_64 rng(81);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  for (int t = 0; t < 500; ++t) {
    const double a = u(rng), b = a + std::abs(u(rng)), c = u(rng), e = c + std::abs(u(rng));
    const Interval x(a, b), y(c, e);
    // x's ends move with s: lo = a + s, hi = b + 2 s.
    const DI xd(D(a) + D::variable(0.0, 0), D(b) + 2.0 * D::variable(0.0, 0));
    const DI yd{D(c), D(e)};
    auto same = [&](const Interval& r, const DI& rd, double dlo, double dhi, const char* what) {
      ASSERT_EQ(r.lo, rd.lo.v) << what;
      ASSERT_EQ(r.hi, rd.hi.v) << what;
      if (!r.valid()) return;
      if (std::isfinite(dlo)) {
        ASSERT_NEAR(rd.lo.d[0], dlo, 1e-12 * (1 + std::abs(dlo))) << what;
      }
      if (std::isfinite(dhi)) {
        ASSERT_NEAR(rd.hi.d[0], dhi, 1e-12 * (1 + std::abs(dhi))) << what;
      }
    };
    same(x + y, xd + yd, 1, 2, "+");
    same(x - y, xd - yd, 1, 2, "-");
    same(x * y, xd * yd, NAN, NAN, "*");
    same(exp(x), exp(xd), std::exp(a), 2 * std::exp(b), "exp");
    same(atan(x), atan(xd), 1 / (1 + a * a), 2 / (1 + b * b), "atan");
    same(tanh(x), tanh(xd), 1 - std::tanh(a) * std::tanh(a), 2 * (1 - std::tanh(b) * std::tanh(b)),
         "tanh");
    same(tan(x), tan(xd), 1 / (std::cos(a) * std::cos(a)), 2 / (std::cos(b) * std::cos(b)), "tan");
    same(sin(x), sin(xd), NAN, NAN, "sin");
    same(cos(x), cos(xd), NAN, NAN, "cos");
    same(square(x), square(xd), NAN, NAN, "square");
    same(pow(x, 3.0), pow(xd, 3.0), 3 * a * a, 6 * b * b, "pow");
    if (c > 0) {
      same(x / y, xd / yd, NAN, NAN, "/");
      same(log(y), log(yd), 0, 0, "log");
      same(sqrt(y), sqrt(yd), 0, 0, "sqrt");
      same(pow(y, 0.5), pow(yd, 0.5), 0, 0, "pow 0.5");
    }
  }
}

TEST(BasicInterval, PowEnclosesAndInvalidStaysInvalid) {
  std::mt19937_64 rng(82);
  std::uniform_real_distribution<double> u(-3, 3);
  for (double p : {2.0, 3.0, 4.0, -1.0, -2.0, 0.5, 1.5, -0.5}) {
    for (int t = 0; t < 500; ++t) {
      double a = u(rng), b = u(rng);
      if (a > b) std::swap(a, b);
      if (p != std::floor(p)) {
        a = std::abs(a) + 0.01;
        b = a + std::abs(b);
      }
      const Interval r = pow(Interval(a, b), p);
      if (p < 0 && a <= 0 && b >= 0) {
        EXPECT_FALSE(r.valid());
        continue;
      }
      ASSERT_TRUE(r.valid()) << p << " [" << a << "," << b << "]";
      for (int s = 0; s <= 20; ++s) {
        const double x = std::clamp(a + (b - a) * s / 20.0, a, b), v = std::pow(x, p);
        ASSERT_TRUE(r.lo <= v && v <= r.hi) << p << " at " << x;
      }
    }
  }
  // whole() never becomes finite again: a pole inside sin, atan, tanh or a product with 0.
  const Interval pole = tan(Interval(1.0, 2.0));
  EXPECT_FALSE(pole.valid());
  EXPECT_FALSE(sin(pole).valid());
  EXPECT_FALSE(atan(pole).valid());
  EXPECT_FALSE(tanh(pole).valid());
  EXPECT_FALSE(exp(-square(pole)).valid());
  EXPECT_FALSE((pole * Interval(0.0)).valid());
  EXPECT_FALSE((Interval(0.0) / Interval(-1.0, 1.0) + Interval(1.0)).valid());
  // Exact cases are not widened: a sum with 0, a product with 0, 1 or -1.
  EXPECT_EQ(Interval(0.3, 0.7) + Interval(0.0), Interval(0.3, 0.7));
  EXPECT_EQ(Interval(0.3, 0.7) * Interval(0.0), Interval(0.0));
  EXPECT_EQ(Interval(0.3, 0.7) * Interval(-1.0), Interval(-0.7, -0.3));
  const Interval p = Interval(0.3, 0.7) * Interval(3.0);  // inexact: widened
  EXPECT_LT(p.lo, 0.3 * 3.0);
  EXPECT_GT(p.hi, 0.7 * 3.0);
}

// The interval jet encloses value, first and second derivatives of every elementary function
// and operation it supports over a box (compared with nested duals at points of the box).
namespace {
constexpr int kUnary = 14, kBinary = 6;
// The same code for the jets and for the nested duals (one instantiation per type).
template <class S>
S unaryFn(int which, const S& x) {
  using std::atan, std::cos, std::exp, std::log, std::pow, std::sin, std::sqrt, std::tan, std::tanh;
  switch (which) {
    case 0:
      return sin(x);
    case 1:
      return cos(x);
    case 2:
      return tan(x);
    case 3:
      return exp(x);
    case 4:
      return log(x);
    case 5:
      return sqrt(x);
    case 6:
      return atan(x);
    case 7:
      return tanh(x);
    case 8:
      return pow(x, 3.0);
    case 9:
      return pow(x, 2.5);
    case 10:
      return pow(x, -1.5);
    case 11:
      return 1.0 / x;
    case 12:
      return x * x * x - 2.0 * x;
    default:
      return x / (1.0 + x * x);
  }
}
template <class S>
S binaryFn(int which, const S& x, const S& y) {
  using std::atan, std::exp, std::sin, std::sqrt, std::tanh;
  switch (which) {
    case 0:
      return x * y;
    case 1:
      return x / y;
    case 2:
      return sin(x * y);
    case 3:
      return exp(x - y) * y;
    case 4:
      return atan(x * y) + tanh(x + y) * x;
    default:
      return sqrt(x + y) / (x * y + 3.0);
  }
}
}  // namespace

TEST(IntervalJet, EnclosesDerivativesOverTheBox) {
  using JD = auto_bounder_detail::IntervalJet<double, true>;
  using JO = auto_bounder_detail::IntervalJet<double, false>;
  using D1 = Dual<double, 2>;
  using D2 = Dual<D1, 2>;
  std::mt19937_64 rng(91);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto inside = [](const Interval& r, double v) { return r.lo <= v && v <= r.hi; };
  for (int fn = 0; fn < kUnary; ++fn) {
    for (int t = 0; t < 300; ++t) {
      const double lo = 0.2 + 0.8 * u(rng), hi = lo + 0.5 * u(rng);  // in (0, pi/2)
      JD x(Interval(lo, hi));
      x.a = Interval(1.0);
      x.m = JD::kA;
      const JD r = unaryFn(fn, x);
      ASSERT_TRUE(r.valid()) << "function " << fn;
      for (int s = 0; s <= 10; ++s) {
        const double p = std::min(lo + (hi - lo) * s / 10.0, hi);
        const D2 d = unaryFn(fn, D2::variable(D1::variable(p, 0), 0));
        ASSERT_TRUE(inside(r.v, d.v.v)) << "function " << fn << " value at " << p;
        ASSERT_TRUE(inside(r.a, d.v.d[0])) << "function " << fn << " d at " << p;
        ASSERT_TRUE(inside(r.second(), d.d[0].d[0])) << "function " << fn << " dd at " << p;
      }
    }
  }
  for (int fn = 0; fn < kBinary; ++fn) {
    for (int t = 0; t < 300; ++t) {
      const double xl = 0.2 + u(rng), xh = xl + 0.5 * u(rng);
      const double yl = 0.2 + u(rng), yh = yl + 0.5 * u(rng);
      JO x(Interval(xl, xh)), y(Interval(yl, yh));
      x.a = Interval(1.0);
      x.m = JO::kA;
      y.b = Interval(1.0);
      y.m = JO::kB;
      const JO r = binaryFn(fn, x, y);
      ASSERT_TRUE(r.valid()) << "function " << fn;
      for (int s = 0; s < 20; ++s) {
        const double px = std::min(xl + (xh - xl) * u(rng), xh);
        const double py = std::min(yl + (yh - yl) * u(rng), yh);
        const D2 d = binaryFn(fn, D2::variable(D1::variable(px, 0), 0),
                              D2::variable(D1::variable(py, 1), 1));
        ASSERT_TRUE(inside(r.v, d.v.v)) << "function " << fn;
        ASSERT_TRUE(inside(r.a, d.v.d[0])) << "function " << fn;
        ASSERT_TRUE(inside(r.b, d.v.d[1])) << "function " << fn;
        ASSERT_TRUE(inside(r.second(), d.d[0].d[1])) << "function " << fn;
      }
    }
  }
}

// Per-group dual directions (AutoBounder::encloseGroup): an 8-direction pass over the quadruple
// tank (each group of tanks sees 4 of the 8) equals 8 one-direction passes exactly.
TEST(AutoBounder, GroupDualDirectionsMatchOneDirectionPasses) {
  const QuadTank m;
  const AutoBounder<QuadTank> b(m);
  ASSERT_EQ(b.groupCount(), 2);
  Vec<4> q(12.0, 13.0, 4.5, 5.0);
  Mat<4, 4> Q = Mat<4, 4>::Identity() * 0.3;
  Q(0, 1) = Q(1, 0) = 0.05;
  using D8 = Dual<double, 8>;
  using D1 = Dual<double, 1>;
  auto seeded = [&](auto tag, int t0, int width, auto& qd, auto& Qd) {
    using D = decltype(tag);
    for (int i = 0; i < 4; ++i) {
      qd(i) = D(q(i));
      for (int j = 0; j < 4; ++j) Qd(i, j) = D(Q(i, j));
    }
    for (int t = t0; t < t0 + width; ++t) {
      if (t < 4)
        qd(t).d[t - t0] = 1.0;
      else
        Qd(t - 4, t - 4).d[t - t0] = 1.0;
    }
  };
  Vec<4, D8> q8;
  Mat<4, 4, D8> Q8, O8;
  seeded(D8{}, 0, 8, q8, Q8);
  ASSERT_TRUE(b.omega<D8>(q8, Q8, O8));
  Mat<4, 4> Od;
  ASSERT_TRUE(b.omega<double>(q, Q, Od));
  for (int t = 0; t < 8; ++t) {
    Vec<4, D1> q1;
    Mat<4, 4, D1> Q1, O1;
    seeded(D1{}, t, 1, q1, Q1);
    ASSERT_TRUE(b.omega<D1>(q1, Q1, O1));
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        EXPECT_EQ(O8(i, j).v, Od(i, j));
        EXPECT_EQ(O8(i, j).d[t], O1(i, j).d[0]) << t << " " << i << " " << j;
      }
  }
}
