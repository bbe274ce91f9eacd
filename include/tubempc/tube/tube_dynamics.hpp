// The ellipsoidal tube ODE (method section 2, Theorem 1):
//   q' = f(q, q_w) + G u_x
//   Q' = Phi(q, Q, lambda, kappa, K)
//      = A Q + Q A^T - G K Q - Q K^T G^T + (1/lambda) Q + lambda B Q_w B^T
//        + (1/kappa) Q + kappa Omega(q, Q),      A = df/dx(q, q_w), B = df/dw(q, q_w).
// As an ordinary ODE, z = (q, vech Q) in R^nz with nz = nx + nx(nx+1)/2 and the tube
// controls v = (lambda, kappa, u_x, K row by row) in R^nv, nv = 2 + nu + nu nx.
// Everything is generic in the scalar type (for automatic differentiation).
// A StateInputGain model x' = f(x, w) + G(x) u (method section 11) has
//   q' = f(q, q_w) + G(q) u_x,  A replaced by A_u = d/dx (f + G(x) u_x) at q,  G by G(q),
//   Omega(q, Q, u_x, K) the bound of the closed-loop field's remainder,
// on a generic path (the structured kernels below assume the constant G).
// "method" = docs/method.md, the project's method page.
#pragma once
#include <array>
#include <type_traits>

#include "tubempc/model/derivatives.hpp"
#include "tubempc/model/linearization.hpp"
#include "tubempc/tube/bounder.hpp"
#include "tubempc/tube/shape_kernel.hpp"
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

/// The parts of Phi that its Jacobian (tube_jacobian.hpp) reuses.
template <int NX, int NW, class T>
struct ShapeTerms {
  Mat<NX, NX, T> Acl;       ///< A - G K
  Mat<NW, NX, T> W;         ///< Q_w B^T
  Vec<symSize(NX), T> BWB;  ///< vech(B Q_w B^T)
};

template <InputAffineModel M, TubeBounder<M> Bounder>
class TubeDynamics {
 public:
  using Layout = TubeLayout<M>;
  static constexpr int nx = M::nx, nu = M::nu, nw = M::nw;
  /// x' = f(x, w) + G(x) u: the generic path of method section 11.
  static constexpr bool kStateGain = StateInputGain<M>;
  static constexpr int nz = Layout::nz, nv = Layout::nv, nQ = Layout::nQ;
  template <class T>
  using Terms = ShapeTerms<nx, nw, T>;

  TubeDynamics(const M& model, const Bounder& bounder)
      : model_(model), bounder_(bounder), lin_(model_) {
    checkStateGain(model_);
    const auto& G = model_.system().G;
    for (int l = 0; l < nu; ++l)
      for (int r = 0; r < nx; ++r)
        if (G(r, l) != 0.0) gRows_[l][gNnz_[l]++] = r;
    buildStructure();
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

  /// Omega at (q, Q) for the centre input u_x and gain K (which only a G(x) bounder reads).
  template <class T>
  bool bound(const Vec<nx, T>& q, const Mat<nx, nx, T>& Q, const Vec<nu, T>& ux,
             const Mat<nu, nx, T>& K, Mat<nx, nx, T>& Om) const {
    if constexpr (kStateGain)
      return bounder_.template omega<T>(q, Q, ux, K, Om);
    else
      return bounder_.template omega<T>(q, Q, Om);
  }

  /// The input gain at x: G(x), or the constant G.
  template <class T>
  void gain(const Vec<nx, T>& x, Mat<nx, nu, T>& G) const {
    inputGain<M, T>(model_, x, G);
  }

  /// Phi of method sections 2 and 11 (u_x enters only with a G(x)). False where the bounder
  /// is not valid.
  template <class T>
  bool phi(const Vec<nx, T>& q, const Mat<nx, nx, T>& Q, const T& lambda, const T& kappa,
           const Vec<nu, T>& ux, const Mat<nu, nx, T>& K, Mat<nx, nx, T>& Qdot) const {
    const Vec<nz, T> z = Layout::packState(q, Q);
    const Vec<nv, T> v = Layout::packControls(lambda, kappa, ux, K);
    Vec<nz, T> zdot;
    if (!rhs<T>(z, v, zdot)) return false;
    unpackSym<nx>(Vec<nQ, T>(zdot.template tail<nQ>()), Qdot);
    return true;
  }

  /// Phi of method section 2. Returns false where the bounder is not valid.
  template <class T>
  bool phi(const Vec<nx, T>& q, const Mat<nx, nx, T>& Q, const T& lambda, const T& kappa,
           const Mat<nu, nx, T>& K, Mat<nx, nx, T>& Qdot) const requires(!kStateGain) {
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

  /// Centre dynamics q' = f(q, q_w) + G(q) u_x.
  template <class T>
  void centre(const Vec<nx, T>& q, const Vec<nu, T>& ux, Vec<nx, T>& qdot) const {
    const Vec<nw, T> qw = model_.system().W.q.template cast<T>();
    if constexpr (kStateGain) {
      fieldRhs<M, T>(model_, q, ux, qw, qdot);
    } else {
      Vec<nx, T> fx;
      model_.template f<T>(q, qw, fx);
      centreRate<T>(fx, ux.data(), qdot.data());
    }
  }

  /// The tube ODE z' = F(z, v) on packed states. Returns false where Phi is undefined.
  template <class T>
  bool rhs(const Vec<nz, T>& z, const Vec<nv, T>& v, Vec<nz, T>& zdot) const {
    if constexpr (kStateGain)
      return rhsStateGain<T>(z, v, zdot);
    else
      return rhsConstantGain<T>(z, v, zdot);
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
  template <class T>
  bool rhsConstantGain(const Vec<nz, T>& z, const Vec<nv, T>& v, Vec<nz, T>& zdot) const {
    const Vec<nx, T> q = z.template head<nx>();
    Mat<nx, nx, T> Q, A, Om;
    unpackSym<nx>(z.template tail<nQ>(), Q);
    if (!bounder_.template omega<T>(q, Q, Om)) return false;
    Mat<nx, nw, T> B;
    Vec<nx, T> fx;
    if constexpr (std::is_same_v<T, double>) {
      // A constant B is not needed (W0_, BWB0_ hold its terms): the state directions alone
      // give A and f as linearizeAt does (the same nonlinear directions, all of them states).
      if (stateOnly_)
        lin_.stateJacobian(model_, q, model_.system().W.q, A, fx);
      else
        linearizeAt<T>(q, A, B, &fx);
      centreRate<T>(fx, v.data() + Layout::kUx, zdot.data());
      shapeRateD<false>(A, B, Om, Q, v, zdot.data() + nx, nullptr);  // no terms to keep
    } else {
      linearizeAt<T>(q, A, B, &fx);
      Terms<T> t;
      rate<T>(fx, A, B, Om, Q, v, zdot, t);
    }
    return true;
  }

  // rhs() of method section 11: A_u, G(q) and f + G(q) u_x from one dual pass over q, B from
  // one over w, Omega(q, Q, u_x, K), and the generic shape kernel with Acl = A_u - G(q) K.
  template <class T>
  bool rhsStateGain(const Vec<nz, T>& z, const Vec<nv, T>& v, Vec<nz, T>& zdot) const {
    const Vec<nx, T> q = z.template head<nx>();
    Mat<nx, nx, T> Q, Om, Au;
    unpackSym<nx>(Vec<nQ, T>(z.template tail<nQ>()), Q);
    const Vec<nu, T> ux = v.template segment<nu>(Layout::kUx);
    Mat<nu, nx, T> K;
    Layout::unpackK(v, K);
    if (!bounder_.template omega<T>(q, Q, ux, K, Om)) return false;
    const Vec<nw, T> qw = model_.system().W.q.template cast<T>();
    Mat<nx, nu, T> G;
    Mat<nx, nw, T> B;
    Vec<nx, T> qdot;
    fieldJacobianX<M, T>(model_, q, ux, qw, Au, G, qdot);
    disturbanceJacobian<M, T>(model_, q, qw, B);
    Terms<T> t;
    t.Acl = Au;
    for (int i = 0; i < nx; ++i)
      for (int j = 0; j < nx; ++j)
        for (int l = 0; l < nu; ++l) t.Acl(i, j) -= G(i, l) * K(l, j);
    zdot.template head<nx>() = qdot;
    shapeFromAcl<T>(B, Om, Q, v(Layout::kLambda), v(Layout::kKappa), zdot.data() + nx, t);
    return true;
  }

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

  // vech Phi into out[0..nQ): Phi is symmetric, so only its upper triangle is formed. At
  // T = double (shapeRateD) the products skip the structural zeros of A - G K and B, and a
  // constant B gives constant W and vech(B Q_w B^T); other scalars (duals, intervals) may carry
  // a derivative or an enclosure through a zero value, so nothing is skipped for them.
  template <class T>
  void shapeRate(const Mat<nx, nx, T>& A, const Mat<nx, nw, T>& B, const Mat<nx, nx, T>& Om,
                 const Mat<nx, nx, T>& Q, const Vec<nv, T>& v, T* out, Terms<T>& t) const {
    if constexpr (std::is_same_v<T, double>) {
      shapeRateD<true>(A, B, Om, Q, v, out, &t);
    } else {
      aclInto<T>(A, v, t.Acl);
      shapeFromAcl<T>(B, Om, Q, v(Layout::kLambda), v(Layout::kKappa), out, t);
    }
  }

  // The generic kernel of shapeRate() from t.Acl: vech Phi into out, t.W and t.BWB.
  template <class T>
  void shapeFromAcl(const Mat<nx, nw, T>& B, const Mat<nx, nx, T>& Om, const Mat<nx, nx, T>& Q,
                    const T& lambda, const T& kappa, T* out, Terms<T>& t) const {
    const auto& sys = model_.system();
    for (int j = 0; j < nx; ++j)
      for (int a = 0; a < nw; ++a) {
        T s(0);
        for (int b = 0; b < nw; ++b) s += sys.W.Q(a, b) * B(j, b);
        t.W(a, j) = s;
      }
    Mat<nx, nx, T> P;  // (Acl Q)^T: P.col(r) = sum_j Acl(r, j) Q.col(j) (Q symmetric)
    for (int r = 0; r < nx; ++r) {
      Vec<nx, T> acc = Vec<nx, T>::Zero();
      for (int j = 0; j < nx; ++j) acc += t.Acl(r, j) * Q.col(j);
      P.col(r) = acc;
    }
    const T c = T(1) / lambda + T(1) / kappa;
    for (int r = 0, k = 0; r < nx; ++r)
      for (int s = r; s < nx; ++s, ++k) {
        T bwb(0);
        for (int a = 0; a < nw; ++a) bwb += B(r, a) * t.W(a, s);
        t.BWB(k) = bwb;
        T q = P(s, r) + P(r, s);  // (Acl Q + Q Acl^T)(r, s)
        q += c * Q(r, s);
        q += lambda * bwb;
        q += kappa * Om(r, s);
        out[k] = q;
      }
  }

  // Acl = A - G K over G's nonzeros, row l of K being v's entries kIndex(l, 0..nx).
  template <class T>
  void aclInto(const Mat<nx, nx, T>& A, const Vec<nv, T>& v, Mat<nx, nx, T>& Acl) const {
    const auto& G = model_.system().G;
    Acl = A;
    for (int l = 0; l < nu; ++l)
      for (int k = 0; k < gNnz_[l]; ++k) {
        const int r = gRows_[l][k];
        for (int j = 0; j < nx; ++j) Acl(r, j) -= G(r, l) * v(Layout::kIndex(l, j));
      }
  }

  // The value kernel at T = double, on the structure of buildStructure(): the quadrotor's
  // A - G K has 39 of 100 entries that may be nonzero, B 3 of 10 rows, and B is constant.
  // The arithmetic is the generic kernel's less products with structural zeros (which change
  // at most the sign of a zero result); vech Phi is formed along the columns of the lower
  // triangle (Q and Omega are symmetric), so that its operands are contiguous and the loops
  // vectorise (in AVX2 where the CPU has it: tube/shape_kernel.hpp). With kTerms, the terms
  // the Jacobian reuses are stored in *t (rhs needs none). Plain loops: Eigen routes fixed
  // 10 x 10 products through its blocked GEMM, which costs several times the multiply-adds.
  template <bool kTerms>
  void shapeRateD(const Mat<nx, nx>& A, const Mat<nx, nw>& B, const Mat<nx, nx>& Om,
                  const Mat<nx, nx>& Q, const Vec<nv>& v, double* out, Terms<double>* t) const {
    const double lambda = v(Layout::kLambda), kappa = v(Layout::kKappa);
    shape_kernel::ShapeArgs a;
    a.n = nx;
    a.rowStart = rowStart_.data();
    a.off = off_.data();
    a.gRow = gRow_.data();
    // Rows of A - G K: in full in t->Acl with kTerms; else A's rows, G's rows formed in the
    // kernel from A and K (rhs keeps no Acl).
    const double* bwb = BWB0_.data();
    Vec<nQ> bwbLocal;
    if constexpr (kTerms) {
      aclInto<double>(A, v, t->Acl);
      if (bConst_) {
        t->W = W0_;
        t->BWB = BWB0_;
      } else {
        wbwb(B, t->W, t->BWB);
      }
      bwb = t->BWB.data();
      a.aclA = a.aclG = t->Acl.data();
    } else {
      if (!bConst_) {
        Mat<nw, nx> W;
        wbwb(B, W, bwbLocal);
        bwb = bwbLocal.data();
      }
      a.aclA = A.data();
      a.K = v.data() + Layout::kK;
      a.gStart = gStart_.data();
      a.gInput = gInput_.data();
      a.gValue = gValue_.data();
    }
    // P = (Acl Q)^T and vech Phi in the multi-versioned kernel (tube/shape_kernel.hpp): the
    // generic kernel's sums in its order over the nonzeros of A - G K.
    double work[2 * nx * nx + nx];
    a.Q = Q.data();
    a.Om = Om.data();
    a.bwb = bwb;
    a.c = 1.0 / lambda + 1.0 / kappa;
    a.lambda = lambda;
    a.kappa = kappa;
    a.work = work;
    a.out = out;
    shape_kernel::shapeRate(a);
  }

  // W = Q_w B^T and vech(B W) over B's rows that may be nonzero (a zero row gives a zero row
  // of B W, formed as the generic kernel's sum of zero products would: +0).
  void wbwb(const Mat<nx, nw>& B, Mat<nw, nx>& W, Vec<nQ>& BWB) const {
    const auto& Qw = model_.system().W.Q;
    for (int j = 0; j < nx; ++j)
      for (int a = 0; a < nw; ++a) {
        double s = 0.0;
        for (int b = 0; b < nw; ++b) s += Qw(a, b) * B(j, b);
        W(a, j) = s;
      }
    for (int r = 0, k = 0; r < nx; ++r)
      for (int s = r; s < nx; ++s, ++k) {
        double bwb = 0.0;
        if (bRow_[r])
          for (int a = 0; a < nw; ++a) bwb += B(r, a) * W(a, s);
        BWB(k) = bwb;
      }
  }

  // The structural nonzeros of A = df/dx and B = df/dw (f_i's dependence on x_j, w_a, traced
  // by the structured linearisation; all entries for a model it does not trace), hence of
  // A - G K (G's rows in full); B is constant when the structured linearisation finds no
  // nonlinear disturbance direction, and then W, vech(B Q_w B^T) are formed here once.
  void buildStructure() {
    std::array<std::array<bool, nx + nw>, nx> dep;
    for (int i = 0; i < nx; ++i)
      for (int j = 0; j < nx + nw; ++j) dep[i][j] = lin_.pattern()(i, j) != 0.0;
    std::array<bool, nx> gRow{};
    for (int l = 0; l < nu; ++l)
      for (int k = 0; k < gNnz_[l]; ++k) gRow[gRows_[l][k]] = true;
    for (int r = 0; r < nx; ++r) {
      gRow_[r] = gRow[r];
      rowStart_[r + 1] = rowStart_[r];
      for (int j = 0; j < nx; ++j)
        if (gRow[r] || dep[r][j]) off_[rowStart_[r + 1]++] = j * nx;
      // G's nonzeros in row r by input, in aclInto's order.
      gStart_[r + 1] = gStart_[r];
      for (int l = 0; l < nu; ++l)
        if (model_.system().G(r, l) != 0.0) {
          gInput_[gStart_[r + 1]] = l;
          gValue_[gStart_[r + 1]++] = model_.system().G(r, l);
        }
      for (int a = 0; a < nw; ++a) bRow_[r] = bRow_[r] || dep[r][nx + a];
    }
    bConst_ = lin_.structured() && lin_.nonlinearDirections() < nx + nw;
    for (int k = 0; bConst_ && k < lin_.nonlinearDirections(); ++k)
      bConst_ = lin_.direction(k) < nx;
    if (bConst_) wbwb(lin_.constantB(), W0_, BWB0_);
    // stateJacobian() takes the same path as lin_() only where neither falls back.
    stateOnly_ = bConst_ && lin_.nonlinearStateDirections() < nx;
  }

  M model_;
  Bounder bounder_;
  StructuredLinearization<M> lin_;
  std::array<std::array<int, nx>, nu> gRows_{};  ///< nonzero rows of each column of G
  std::array<int, nu> gNnz_{};
  std::array<int, nx + 1> rowStart_{};  ///< row r of A - G K: entries rowStart_[r] .. [r + 1]
  std::array<int, nx * nx> off_{};      ///< per entry: its column times nx
  std::array<bool, nx> gRow_{};         ///< rows of G with a nonzero
  std::array<int, nx + 1> gStart_{};    ///< G's nonzeros of row r: gStart_[r] .. [r + 1]
  std::array<int, nx * nu> gInput_{};   ///< their column (input)
  std::array<double, nx * nu> gValue_{};
  std::array<bool, nx> bRow_{};  ///< rows of B that may be nonzero
  bool bConst_ = false;          ///< B = lin_.constantB() everywhere: W0_, BWB0_ hold its terms
  bool stateOnly_ = false;       ///< rhs<double> needs A and f only (lin_.stateJacobian)
  Mat<nw, nx> W0_ = Mat<nw, nx>::Zero();
  Vec<nQ> BWB0_ = Vec<nQ>::Zero();
};

}  // namespace tubempc
