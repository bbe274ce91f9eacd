// The structured linearisation (model/linearization.hpp) against the full dual of
// linearize() and jacobianX() for all five models at random points: the values and the
// nonlinear columns bit for bit, every entry equal (==: a zero may differ in its sign).
#include "tubempc/model/linearization.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "cstr/cstr.hpp"
#include "pendulum/pendulum.hpp"
#include "quadrotor/quadrotor.hpp"
#include "quadtank/quadtank.hpp"
#include "tubempc/model/derivatives.hpp"
#include "vanderpol/vanderpol.hpp"

using namespace tubempc;

namespace {

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Nonzeros of A where the pattern P has a zero.
template <int N>
int outsidePattern(const Mat<N, N>& P, const Mat<N, N>& A) {
  return static_cast<int>((A.array() != 0.0 && P.array() == 0.0).count());
}

// Entries of [A B] that differ from linearize()'s at (x, w), plus a failure if fx or a
// nonlinear column is not bitwise the full dual's or a nonzero of A lies outside the pattern.
template <class M>
int mismatches(const StructuredLinearization<M>& lin, const M& m, const Vec<M::nx>& x,
               const Vec<M::nw>& w) {
  constexpr int nx = M::nx, nw = M::nw;
  Mat<nx, nx> A, Aref, Ax;
  Mat<nx, nw> B, Bref;
  Vec<nx> fx, fref, fxx, fxref;
  linearize(m, x, w, Aref, Bref, &fref);
  lin(m, x, w, A, B, &fx);
  int bad = 0;
  for (int i = 0; i < nx; ++i) {
    bad += !sameBits(fx(i), fref(i));
    for (int j = 0; j < nx; ++j) bad += !(A(i, j) == Aref(i, j));
    for (int j = 0; j < nw; ++j) bad += !(B(i, j) == Bref(i, j));
  }
  // The traced pattern (the CE integrator's dynamicsSparsity()) covers every nonzero.
  bad += outsidePattern<nx>(lin.statePattern(), Aref);
  for (int k = 0; k < lin.nonlinearDirections(); ++k) {
    const int j = lin.direction(k);
    for (int i = 0; i < nx; ++i)
      bad += !sameBits(j < nx ? A(i, j) : B(i, j - nx), j < nx ? Aref(i, j) : Bref(i, j - nx));
  }
  // The state directions only, against jacobianX().
  Mat<nx, nx> Axref;
  jacobianX(m, x, w, Axref, fxref);
  lin.stateJacobian(m, x, w, Ax, fxx);
  for (int i = 0; i < nx; ++i) {
    bad += !sameBits(fxx(i), fxref(i));
    for (int j = 0; j < nx; ++j) bad += !(Ax(i, j) == Axref(i, j));
  }
  return bad;
}

// Random points x = centre + spread * U(-1, 1), w = q_w + U(-1, 1).
template <class M>
void expectSame(const M& m, const Vec<M::nx>& centre, double spread, int directions) {
  const StructuredLinearization<M> lin(m);
  EXPECT_TRUE(lin.structured()) << M::kName;
  EXPECT_EQ(lin.nonlinearDirections(), directions) << M::kName;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 200; ++trial) {
    Vec<M::nx> x;
    Vec<M::nw> w = m.system().W.q;
    for (int i = 0; i < M::nx; ++i) x(i) = centre(i) + spread * u(rng);
    for (int i = 0; i < M::nw; ++i) w(i) += u(rng);
    ASSERT_EQ(mismatches(lin, m, x, w), 0) << M::kName << " trial " << trial;
  }
}

}  // namespace

TEST(StructuredLinearization, EqualsTheFullDualForEveryModel) {
  expectSame(Quadrotor(), Vec<10>::Zero(), 1.2, 2);        // tan(x7), tan(x8)
  expectSame(Pendulum(), Vec<2>::Zero(), 3.0, 1);          // sin(x1)
  expectSame(Cstr(), Vec<2>::Zero(), 5.0, 2);              // exp(-E/T) CA
  expectSame(QuadTank(), Vec<4>::Constant(10.0), 9.0, 4);  // sqrt(h_i)
  expectSame(VanDerPol(), Vec<2>::Zero(), 3.0, 2);         // x1^2 x2
}

TEST(StructuredLinearization, QuadrotorStructure) {
  const Quadrotor m;
  const StructuredLinearization<Quadrotor> lin(m);
  ASSERT_EQ(lin.nonlinearDirections(), 2);
  EXPECT_EQ(lin.direction(0), 6);
  EXPECT_EQ(lin.direction(1), 7);
  EXPECT_EQ(lin.nonlinearStateDirections(), 2);
  EXPECT_EQ(lin.constantA()(6, 6), -m.params().d1);
  EXPECT_EQ(lin.constantB()(0, 0), 1.0);
  // The pattern is tight: at a generic point A has a nonzero at each of its entries.
  Mat<10, 10> A;
  Mat<10, 3> B;
  linearize(m, Vec<10>(Vec<10>::Constant(0.3)), m.system().W.q, A, B);
  const Mat<10, 10>& P = lin.statePattern();
  EXPECT_EQ(P.sum(), (A.array() != 0.0).count());
  EXPECT_EQ(P(0, 3), 1.0);  // p_x' = v_x
  EXPECT_EQ(P(0, 0), 0.0);
  // The check counts a nonzero outside the pattern: the pattern without p_x' = v_x.
  Mat<10, 10> missing = P;
  missing(0, 3) = 0.0;
  EXPECT_EQ(outsidePattern<10>(missing, A), 1);
  EXPECT_EQ(outsidePattern<10>(P, A), 0);
}

TEST(StructuredLinearization, WrongOrMissingConstantsAreCaught) {
  const Pendulum m;
  const Vec<2> x(0.3, -0.2);
  const Vec<1> w(0.1);
  EXPECT_EQ(mismatches(StructuredLinearization<Pendulum>(m), m, x, w), 0);
  for (const double damping : {0.3, 0.0}) {
    PendulumParams p;
    p.damping = damping;
    const StructuredLinearization<Pendulum> other((Pendulum(p)));
    EXPECT_EQ(mismatches(other, m, x, w), 2) << damping;
  }
}

namespace {
// A model whose f refuses the tracer (constrained to double and duals): the full dual.
struct AbsModel {
  static constexpr int nx = 2, nu = 1, nw = 1;
  static constexpr const char* kName = "abs";
  SystemData<nx, nu, nw> sys;
  template <class T>
  requires(std::is_floating_point_v<T> || IsDual<T>::value) void f(const Vec<nx, T>& x,
                                                                   const Vec<nw, T>& w,
                                                                   Vec<nx, T>& out) const {
    using std::abs;
    out(0) = x(1) + w(0);
    out(1) = abs(x(0)) * 2.0 - x(1);
  }
  const SystemData<nx, nu, nw>& system() const { return sys; }
};
}  // namespace

TEST(StructuredLinearization, FallsBackToTheFullDual) {
  static_assert(InputAffineModel<AbsModel> && !PairTraceable<AbsModel>);
  const AbsModel m;
  const StructuredLinearization<AbsModel> lin(m);
  EXPECT_FALSE(lin.structured());
  EXPECT_EQ(lin.statePattern(), (Mat<2, 2>::Ones()));  // untraced: every entry may be nonzero
  for (const double x0 : {-0.7, 0.4})
    EXPECT_EQ(mismatches(lin, m, Vec<2>(x0, 1.0), Vec<1>(0.2)), 0);
}
