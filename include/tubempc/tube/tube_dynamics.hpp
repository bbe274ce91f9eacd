// The ellipsoidal tube ODE (method section 2, Theorem 1):
//   q' = f(q, q_w) + G u_x
//   Q' = Phi(q, Q, lambda, kappa, K)
//      = A Q + Q A^T - G K Q - Q K^T G^T + (1/lambda) Q + lambda B Q_w B^T
//        + (1/kappa) Q + kappa Omega(q, Q),      A = df/dx(q, q_w), B = df/dw(q, q_w).
// As an ordinary ODE, z = (q, vech Q) in R^nz with nz = nx + nx(nx+1)/2 and the tube
// controls v = (lambda, kappa, u_x, K row by row) in R^nv, nv = 2 + nu + nu nx.
// Everything is generic in the scalar type (for automatic differentiation).
// "method" = docs/method.md, the project's method page.
#pragma once
#include "tubempc/model/derivatives.hpp"
#include "tubempc/tube/bounder.hpp"
#include "tubempc/tube/sym_pack.hpp"

namespace tubempc {

/// Sizes and offsets of the tube state z and the tube controls v for model M.
template <InputAffineModel M>
struct TubeLayout {
  static constexpr int nx = M::nx, nu = M::nu, nw = M::nw;
  static constexpr int nQ = symSize(nx);
  static constexpr int nz = nx + nQ;           ///< tube states (65 for the quadrotor)
  static constexpr int nv = 2 + nu + nu * nx;  ///< tube controls (35 for the quadrotor)
  static constexpr int kLambda = 0, kKappa = 1, kUx = 2, kK = 2 + nu;

  /// Entry (i, j) of K (nu x nx) in v.
  static constexpr int kIndex(int i, int j) { return kK + i * nx + j; }

  template <class T>
  static Vec<nv, T> packControls(T lambda, T kappa, const Vec<nu, T>& ux, const Mat<nu, nx, T>& K) {
    Vec<nv, T> v;
    v(kLambda) = lambda;
    v(kKappa) = kappa;
    v.template segment<nu>(kUx) = ux;
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j < nx; ++j) v(kIndex(i, j)) = K(i, j);
    return v;
  }
  template <class T>
  static void unpackK(const Vec<nv, T>& v, Mat<nu, nx, T>& K) {
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j < nx; ++j) K(i, j) = v(kIndex(i, j));
  }
  template <class T>
  static Vec<nz, T> packState(const Vec<nx, T>& q, const Mat<nx, nx, T>& Q) {
    Vec<nz, T> z;
    z.template head<nx>() = q;
    packSym<nx>(Q, z.template tail<nQ>());
    return z;
  }
};

template <InputAffineModel M, NonlinearityBounder<M> Bounder>
class TubeDynamics {
 public:
  using Layout = TubeLayout<M>;
  static constexpr int nx = M::nx, nu = M::nu, nw = M::nw;
  static constexpr int nz = Layout::nz, nv = Layout::nv, nQ = Layout::nQ;

  TubeDynamics(const M& model, const Bounder& bounder) : model_(model), bounder_(bounder) {}

  const M& model() const { return model_; }
  const Bounder& bounder() const { return bounder_; }

  /// Phi of method section 2. Returns false where the bounder is not valid.
  template <class T>
  bool phi(const Vec<nx, T>& q, const Mat<nx, nx, T>& Q, const T& lambda, const T& kappa,
           const Mat<nu, nx, T>& K, Mat<nx, nx, T>& Qdot) const {
    const auto& sys = model_.system();
    const Vec<nw, T> qw = sys.W.q.template cast<T>();
    Mat<nx, nx, T> A;
    Mat<nx, nw, T> B;
    linearize(model_, q, qw, A, B);
    Mat<nx, nx, T> Om;
    if (!bounder_.template omega<T>(q, Q, Om)) return false;
    const Mat<nx, nx, T> Acl = A - sys.G.template cast<T>() * K;
    Mat<nx, nx, T> AQ = Acl * Q;
    Qdot = AQ + AQ.transpose();
    Qdot += (T(1) / lambda + T(1) / kappa) * Q;
    Qdot += lambda * (B * sys.W.Q.template cast<T>() * B.transpose());
    Qdot += kappa * Om;
    return true;
  }

  /// Centre dynamics q' = f(q, q_w) + G u_x.
  template <class T>
  void centre(const Vec<nx, T>& q, const Vec<nu, T>& ux, Vec<nx, T>& qdot) const {
    const Vec<nw, T> qw = model_.system().W.q.template cast<T>();
    model_.template f<T>(q, qw, qdot);
    qdot += model_.system().G.template cast<T>() * ux;
  }

  /// The tube ODE z' = F(z, v) on packed states. Returns false where Phi is undefined.
  template <class T>
  bool rhs(const Vec<nz, T>& z, const Vec<nv, T>& v, Vec<nz, T>& zdot) const {
    const Vec<nx, T> q = z.template head<nx>();
    Mat<nx, nx, T> Q;
    unpackSym<nx>(z.template tail<nQ>(), Q);
    Mat<nu, nx, T> K;
    Layout::unpackK(v, K);
    Vec<nx, T> qdot;
    centre<T>(q, v.template segment<nu>(Layout::kUx), qdot);
    Mat<nx, nx, T> Qdot;
    if (!phi<T>(q, Q, v(Layout::kLambda), v(Layout::kKappa), K, Qdot)) return false;
    zdot.template head<nx>() = qdot;
    packSym<nx>(Qdot, zdot.template tail<nQ>());
    return true;
  }

 private:
  M model_;
  Bounder bounder_;
};

}  // namespace tubempc
