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
#include <array>
#include <type_traits>

#include "tubempc/model/derivatives.hpp"
#include "tubempc/model/linearization.hpp"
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

namespace tube_detail {
// An exact zero of a double contributes nothing to a product and is skipped; any other scalar
// (a dual, an interval) may carry a derivative or an enclosure through a zero value, so
// nothing is skipped for it. Skipping changes at most the sign of a zero result.
template <class T>
bool isZero(const T&) {
  return false;
}
inline bool isZero(double x) { return x == 0.0; }
}  // namespace tube_detail

/// The parts of Phi that its Jacobian (tube_jacobian.hpp) reuses.
template <int NX, int NW, class T>
struct ShapeTerms {
  Mat<NX, NX, T> Acl;       ///< A - G K
  Mat<NW, NX, T> W;         ///< Q_w B^T
  Vec<symSize(NX), T> BWB;  ///< vech(B Q_w B^T)
};

template <InputAffineModel M, NonlinearityBounder<M> Bounder>
class TubeDynamics {
 public:
  using Layout = TubeLayout<M>;
  static constexpr int nx = M::nx, nu = M::nu, nw = M::nw;
  static constexpr int nz = Layout::nz, nv = Layout::nv, nQ = Layout::nQ;
  template <class T>
  using Terms = ShapeTerms<nx, nw, T>;

  TubeDynamics(const M& model, const Bounder& bounder)
      : model_(model), bounder_(bounder), lin_(model_) {
    const auto& G = model_.system().G;
    for (int l = 0; l < nu; ++l)
      for (int r = 0; r < nx; ++r)
        if (G(r, l) != 0.0) gRows_[l][gNnz_[l]++] = r;
  }

  const M& model() const { return model_; }
  const Bounder& bounder() const { return bounder_; }
  /// The structured linearisation of the model (model/linearization.hpp).
  const StructuredLinearization<M>& linearization() const { return lin_; }

  /// A, B (and fx) at (q, q_w): the structured linearisation at T = double, linearize()
  /// otherwise (duals and tracers of q must see every direction's dependence on q).
  template <class T>
  void linearizeAt(const Vec<nx, T>& q, Mat<nx, nx, T>& A, Mat<nx, nw, T>& B,
                   Vec<nx, T>* fx = nullptr) const {
    if constexpr (std::is_same_v<T, double>)
      lin_(model_, q, model_.system().W.q, A, B, fx);
    else
      linearize(model_, q, Vec<nw, T>(model_.system().W.q.template cast<T>()), A, B, fx);
  }

  /// Phi of method section 2. Returns false where the bounder is not valid.
  template <class T>
  bool phi(const Vec<nx, T>& q, const Mat<nx, nx, T>& Q, const T& lambda, const T& kappa,
           const Mat<nu, nx, T>& K, Mat<nx, nx, T>& Qdot) const {
    Mat<nx, nx, T> A, Om;
    Mat<nx, nw, T> B;
    if (!bounder_.template omega<T>(q, Q, Om)) return false;
    linearizeAt<T>(q, A, B);
    const Vec<nv, T> v = Layout::packControls(lambda, kappa, Vec<nu, T>(Vec<nu, T>::Zero()), K);
    Terms<T> t;
    Vec<nQ, T> packed;
    shapeRate<T>(A, B, Om, Q, v, packed.data(), t);
    unpackSym<nx>(packed, Qdot);
    return true;
  }

  /// Centre dynamics q' = f(q, q_w) + G u_x.
  template <class T>
  void centre(const Vec<nx, T>& q, const Vec<nu, T>& ux, Vec<nx, T>& qdot) const {
    const Vec<nw, T> qw = model_.system().W.q.template cast<T>();
    Vec<nx, T> fx;
    model_.template f<T>(q, qw, fx);
    centreRate<T>(fx, ux.data(), qdot.data());
  }

  /// The tube ODE z' = F(z, v) on packed states. Returns false where Phi is undefined.
  template <class T>
  bool rhs(const Vec<nz, T>& z, const Vec<nv, T>& v, Vec<nz, T>& zdot) const {
    const Vec<nx, T> q = z.template head<nx>();
    Mat<nx, nx, T> Q, A, Om;
    unpackSym<nx>(z.template tail<nQ>(), Q);
    if (!bounder_.template omega<T>(q, Q, Om)) return false;
    Mat<nx, nw, T> B;
    Vec<nx, T> fx;
    linearizeAt<T>(q, A, B, &fx);
    Terms<T> t;
    rate<T>(fx, A, B, Om, Q, v, zdot, t);
    return true;
  }

  /// The value kernel of rhs() from f, A, B at (q, q_w) and Omega at (q, Q): zdot and the
  /// terms the Jacobian reuses. TubeJacobian calls it on the same inputs, so that its zdot is
  /// rhs<double>'s bit for bit (integrators see one function with or without J).
  template <class T>
  void rate(const Vec<nx, T>& fx, const Mat<nx, nx, T>& A, const Mat<nx, nw, T>& B,
            const Mat<nx, nx, T>& Om, const Mat<nx, nx, T>& Q, const Vec<nv, T>& v,
            Vec<nz, T>& zdot, Terms<T>& t) const {
    centreRate<T>(fx, v.data() + Layout::kUx, zdot.data());
    shapeRate<T>(A, B, Om, Q, v, zdot.data() + nx, t);
  }

 private:
  // q' = f + G u_x over G's nonzeros.
  template <class T>
  void centreRate(const Vec<nx, T>& fx, const T* ux, T* qdot) const {
    const auto& G = model_.system().G;
    for (int i = 0; i < nx; ++i) qdot[i] = fx(i);
    for (int l = 0; l < nu; ++l)
      for (int t = 0; t < gNnz_[l]; ++t) {
        const int r = gRows_[l][t];
        qdot[r] += G(r, l) * ux[l];
      }
  }

  // vech Phi into out[0..nQ): Phi is symmetric, so only its upper triangle is formed, and
  // products with exact zeros (of G always, of A - G K and B's rows at T = double: the
  // quadrotor's A - G K has 39 of 100 entries nonzero, B 3 of 10 rows) are skipped. Fixed-size
  // loops: Eigen routes fixed 10 x 10 products through its blocked GEMM, which costs several times
  // the multiply-adds at these sizes.
  template <class T>
  void shapeRate(const Mat<nx, nx, T>& A, const Mat<nx, nw, T>& B, const Mat<nx, nx, T>& Om,
                 const Mat<nx, nx, T>& Q, const Vec<nv, T>& v, T* out, Terms<T>& t) const {
    using tube_detail::isZero;
    const auto& sys = model_.system();
    const auto& G = sys.G;
    const auto& Qw = sys.W.Q;
    const T lambda = v(Layout::kLambda), kappa = v(Layout::kKappa);
    // Acl = A - G K, row l of K being v's entries kIndex(l, 0..nx).
    t.Acl = A;
    for (int l = 0; l < nu; ++l)
      for (int k = 0; k < gNnz_[l]; ++k) {
        const int r = gRows_[l][k];
        for (int j = 0; j < nx; ++j) t.Acl(r, j) -= G(r, l) * v(Layout::kIndex(l, j));
      }
#pragma GCC unroll 16
    // W = Q_w B^T. Loops are unrolled (their sizes are fixed): the packed loop's bounds
    // depend on r, which otherwise leaves a loop test per multiply-add.
    for (int j = 0; j < nx; ++j)
      for (int a = 0; a < nw; ++a) {
        T s(0);
        for (int b = 0; b < nw; ++b) s += Qw(a, b) * B(j, b);
        t.W(a, j) = s;
      }
    // P = (Acl Q)^T column by column: P.col(r) = sum_j Acl(r, j) Q.col(j) (Q symmetric).
    Mat<nx, nx, T> P;
    for (int r = 0; r < nx; ++r) {
      Vec<nx, T> acc = Vec<nx, T>::Zero();
#pragma GCC unroll 16
      for (int j = 0; j < nx; ++j)
        if (!isZero(t.Acl(r, j))) acc += t.Acl(r, j) * Q.col(j);
      P.col(r) = acc;
    }
    const T c = T(1) / lambda + T(1) / kappa;
#pragma GCC unroll 16
    for (int r = 0, k = 0; r < nx; ++r) {
      bool bRow = false;  // row r of B has a nonzero: vech(B W) has one in row r
      for (int a = 0; a < nw; ++a) bRow = bRow || !isZero(B(r, a));
#pragma GCC unroll 16
      for (int s = r; s < nx; ++s, ++k) {
        T bwb(0);
        if (bRow)
          for (int a = 0; a < nw; ++a) bwb += B(r, a) * t.W(a, s);
        t.BWB(k) = bwb;
        T q = P(s, r) + P(r, s);  // (Acl Q + Q Acl^T)(r, s)
        q += c * Q(r, s);
        q += lambda * bwb;
        q += kappa * Om(r, s);
        out[k] = q;
      }
    }
  }

  M model_;
  Bounder bounder_;
  StructuredLinearization<M> lin_;
  std::array<std::array<int, nx>, nu> gRows_{};  ///< nonzero rows of each column of G
  std::array<int, nu> gNnz_{};
};

}  // namespace tubempc
