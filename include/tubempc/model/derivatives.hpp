// Derivatives of a model's right-hand side by forward-mode automatic differentiation:
// A = df/dx, B = df/dw (method section 1) and the second derivatives. Works at any scalar
// type T, so that A(q) itself can be differentiated (the tube ODE contains A(q) Q).
#pragma once
#include <algorithm>
#include <array>
#include <cmath>

#include "tubempc/model/dual.hpp"
#include "tubempc/model/system.hpp"

namespace tubempc {

/// A = df/dx (x, w), B = df/dw (x, w), and optionally fx = f(x, w).
template <InputAffineModel M, class T>
void linearize(const M& m, const Vec<M::nx, T>& x, const Vec<M::nw, T>& w, Mat<M::nx, M::nx, T>& A,
               Mat<M::nx, M::nw, T>& B, Vec<M::nx, T>* fx = nullptr) {
  constexpr int nx = M::nx, nw = M::nw;
  using D = Dual<T, nx + nw>;
  Vec<nx, D> xd;
  Vec<nw, D> wd;
  for (int i = 0; i < nx; ++i) xd(i) = D::variable(x(i), i);
  for (int i = 0; i < nw; ++i) wd(i) = D::variable(w(i), nx + i);
  Vec<nx, D> out;
  m.template f<D>(xd, wd, out);
  for (int i = 0; i < nx; ++i) {
    for (int j = 0; j < nx; ++j) A(i, j) = out(i).d[j];
    for (int j = 0; j < nw; ++j) B(i, j) = out(i).d[nx + j];
    if (fx) (*fx)(i) = out(i).v;
  }
}

/// B = df/dw (x, w), seeding the nw disturbance directions only.
template <InputAffineModel M, class T>
void disturbanceJacobian(const M& m, const Vec<M::nx, T>& x, const Vec<M::nw, T>& w,
                         Mat<M::nx, M::nw, T>& B) {
  constexpr int nx = M::nx, nw = M::nw;
  using D = Dual<T, nw>;
  Vec<nx, D> xd, out;
  Vec<nw, D> wd;
  for (int i = 0; i < nx; ++i) xd(i) = D(x(i));
  for (int i = 0; i < nw; ++i) wd(i) = D::variable(w(i), i);
  m.template f<D>(xd, wd, out);
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < nw; ++j) B(i, j) = out(i).d[j];
}

/// A = df/dx (x, w) and fx = f(x, w), seeding the nx state directions only (linearize()
/// seeds nw more for B). Each direction's arithmetic is independent of the others, so A is
/// bitwise linearize()'s.
template <InputAffineModel M>
void jacobianX(const M& m, const Vec<M::nx>& x, const Vec<M::nw>& w, Mat<M::nx, M::nx>& A,
               Vec<M::nx>& fx) {
  constexpr int nx = M::nx, nw = M::nw;
  using D = Dual<double, nx>;
  Vec<nx, D> xd;
  Vec<nw, D> wd;
  for (int i = 0; i < nx; ++i) xd(i) = D::variable(x(i), i);
  for (int i = 0; i < nw; ++i) wd(i) = D(w(i));
  Vec<nx, D> out;
  m.template f<D>(xd, wd, out);
  for (int i = 0; i < nx; ++i) {
    for (int j = 0; j < nx; ++j) A(i, j) = out(i).d[j];
    fx(i) = out(i).v;
  }
}

/// Hessians of every component of f with respect to z = (x, w):
/// H[i](a, b) = d^2 f_i / dz_a dz_b, (nx + nw) x (nx + nw), by nested duals.
template <InputAffineModel M>
void hessians(const M& m, const Vec<M::nx>& x, const Vec<M::nw>& w,
              std::array<Mat<M::nx + M::nw, M::nx + M::nw>, M::nx>& H) {
  constexpr int nx = M::nx, nw = M::nw, nz = nx + nw;
  using D1 = Dual<double, nz>;
  using D2 = Dual<D1, nz>;
  Vec<nx, D2> xd;
  Vec<nw, D2> wd;
  for (int i = 0; i < nz; ++i) {
    const double zi = i < nx ? x(i) : w(i - nx);
    D2 v = D2::variable(D1::variable(zi, i), i);
    if (i < nx)
      xd(i) = v;
    else
      wd(i - nx) = v;
  }
  Vec<nx, D2> out;
  m.template f<D2>(xd, wd, out);
  for (int i = 0; i < nx; ++i)
    for (int a = 0; a < nz; ++a)
      for (int b = 0; b < nz; ++b) H[i](a, b) = out(i).d[a].d[b];
}

/// x' = f(x, w) + G u (G(x) u for a StateInputGain model): the full right-hand side at plain
/// doubles.
template <InputAffineModel M>
void evalRhs(const M& m, const Vec<M::nx>& x, const Vec<M::nu>& u, const Vec<M::nw>& w,
             Vec<M::nx>& xdot) {
  if constexpr (StateInputGain<M>) {
    fieldRhs<M, double>(m, x, u, w, xdot);
  } else {
    m.template f<double>(x, w, xdot);
    xdot.noalias() += m.system().G * u;
  }
}

/// For a StateInputGain model at (x, u, w): A_u = d/dx (f(x, w) + G(x) u) (method section 11),
/// G = G(x) and fx = f(x, w) + G(x) u, by one dual pass over x.
template <InputAffineModel M, class T>
void fieldJacobianX(const M& m, const Vec<M::nx, T>& x, const Vec<M::nu, T>& u,
                    const Vec<M::nw, T>& w, Mat<M::nx, M::nx, T>& A, Mat<M::nx, M::nu, T>& G,
                    Vec<M::nx, T>& fx) {
  constexpr int nx = M::nx, nu = M::nu, nw = M::nw;
  using D = Dual<T, nx>;
  Vec<nx, D> xd, out;
  Vec<nu, D> ud;
  Vec<nw, D> wd;
  for (int i = 0; i < nx; ++i) xd(i) = D::variable(x(i), i);
  for (int i = 0; i < nu; ++i) ud(i) = D(u(i));
  for (int i = 0; i < nw; ++i) wd(i) = D(w(i));
  Mat<nx, nu, D> Gd;
  inputGain<M, D>(m, xd, Gd);
  m.template f<D>(xd, wd, out);
  for (int i = 0; i < nx; ++i) {
    for (int j = 0; j < nu; ++j) {
      out(i) += Gd(i, j) * ud(j);
      G(i, j) = Gd(i, j).v;
    }
    for (int j = 0; j < nx; ++j) A(i, j) = out(i).d[j];
    fx(i) = out(i).v;
  }
}

/// The linearisation of the whole field f(x, w) + G(x) u at (x, u, w): A = d/dx (A_u of
/// method section 11, df/dx for a constant G), B = df/dw and G = G(x).
template <InputAffineModel M>
void linearizeField(const M& m, const Vec<M::nx>& x, const Vec<M::nu>& u, const Vec<M::nw>& w,
                    Mat<M::nx, M::nx>& A, Mat<M::nx, M::nw>& B, Mat<M::nx, M::nu>& G) {
  if constexpr (StateInputGain<M>) {
    disturbanceJacobian<M, double>(m, x, w, B);
    Vec<M::nx> fx;
    fieldJacobianX<M, double>(m, x, u, w, A, G, fx);
  } else {
    (void)u;
    linearize(m, x, w, A, B);
    G = m.system().G;
  }
}

/// nominalDynamics() with the state Jacobian from jac(x, A, fx) (A = df/dx, fx = f at (x, q_w);
/// A an Eigen::Map<Mat<nx, nx>>). J must have nx rows.
template <InputAffineModel M, class Jac>
bool nominalDynamicsWith(const M& m, const VecX& x, const VecX& u, VecX& xdot, MatXX* J,
                         const Jac& jac) {
  constexpr int nx = M::nx, nu = M::nu;
  const auto& sys = m.system();
  const Vec<nx> xx = x;
  if constexpr (StateInputGain<M>) {
    // [A_u G(x)] of method section 11 (jac's A = df/dx lacks the gain's derivative).
    (void)jac;
    Vec<nx> xd;
    if (J) {
      Mat<nx, nx> A;
      Mat<nx, nu> G;
      fieldJacobianX<M, double>(m, xx, Vec<nu>(u.template head<nu>()), sys.W.q, A, G, xd);
      J->leftCols(nx) = A;
      J->middleCols(nx, nu) = G;
    } else {
      evalRhs(m, xx, Vec<nu>(u.template head<nu>()), sys.W.q, xd);
    }
    xdot = xd;
    return xd.allFinite();
  }
  Vec<nx> fx;
  if (J) {
    // A straight into J's first nx columns (contiguous: J has nx rows), without a copy.
    Eigen::Map<Mat<nx, nx>> A(J->data());
    jac(xx, A, fx);
    // G's columns follow A's, contiguous: one copy (the block assignment copies column-wise).
    std::copy_n(sys.G.data(), nx * nu, J->data() + nx * nx);
  } else {
    m.template f<double>(xx, sys.W.q, fx);
  }
  // Fixed-size G u (a run-time-sized product is a call into Eigen's general kernel).
  Vec<nx> xd = fx;
  xd.noalias() += sys.G * u.template head<nu>();
  xdot = xd;
  // Written out: Eigen's allFinite() is an out-of-line call here.
  bool finite = true;
  for (int i = 0; i < nx; ++i) finite = finite && std::isfinite(xd(i));
  return finite;
}

/// The nominal dynamics xdot = f(x, q_w) + G u (u: its first nu entries) of an OCP over the
/// model's states, and with J also [A G] into the first nx + nu columns of *J ([A_u G(x)] for a
/// StateInputGain model). False where xdot is not finite.
template <InputAffineModel M>
bool nominalDynamics(const M& m, const VecX& x, const VecX& u, VecX& xdot, MatXX* J) {
  return nominalDynamicsWith(m, x, u, xdot, J, [&](const Vec<M::nx>& xx, auto& A, Vec<M::nx>& fx) {
    Mat<M::nx, M::nx> Ax;
    jacobianX(m, xx, m.system().W.q, Ax, fx);
    A = Ax;
  });
}

}  // namespace tubempc
