// A fast, exact Jacobian of the tube ODE z' = F(z, v) of tube_dynamics.hpp for any
// InputAffineModel and NonlinearityBounder, using the structure of F instead of one dual
// number with nz + nv directions over the whole right-hand side:
//   q' = f(q, q_w) + G u_x                    dq'/dq = A(q), dq'/du_x = G
//   Q' = Acl Q + Q Acl^T + c Q + lambda B Qw B^T + kappa Omega(q, Q),
//        Acl = A - G K, c = 1/lambda + 1/kappa
//   dQ'/dQ_ab   = Acl E_ab + E_ab Acl^T + c E_ab + kappa dOmega/dQ_ab  (E_ab symmetric unit)
//   dQ'/dq_j    = M_j + M_j^T + kappa dOmega/dq_j,  M_j = (dA/dq_j) Q + lambda (dB/dq_j) Qw B^T
//   dQ'/dlambda = -Q/lambda^2 + B Qw B^T,  dQ'/dkappa = -Q/kappa^2 + Omega
//   dQ'/dK_ij   = -(G e_i)(Q e_j)^T - (Q e_j)(G e_i)^T
// The derivatives of A, B (second derivatives of f) and of Omega are computed at every call
// with small dual numbers seeded only along the directions that can contribute. Those
// directions are found exactly by an evaluation with a dependency-tracing scalar (value + bit
// masks; branches see the same values as the duals do):
//   d: the inputs a quantity depends on (first order),
//   n: the inputs involved in any nonzero second derivative (only nonlinear operations add).
// Inputs outside these masks have exactly zero derivatives, so nothing is sampled or
// guessed. The trace runs at every call only where the dependence may change with the point:
// f's directions are the structured linearisation's (model/linearization.hpp) when it traced
// f, and a bounder that declares a fixed dependence (FixedDependenceBounder: the shipped
// ones) is traced once at construction. For the quadrotor, f is nonlinear in 2 states only
// and Omega depends on 4 of the 65 tube states. No heap allocation in eval(); workspaces are
// fixed-size.
#pragma once
#include <algorithm>
#include <array>
#include <bitset>
#include <cmath>
#include <type_traits>
#include <utility>

#include "tubempc/model/derivatives.hpp"
#include "tubempc/model/dual.hpp"
#include "tubempc/tube/tube_dynamics.hpp"

namespace tubempc {

namespace jacobian_detail {

/// Dependency-tracing scalar over N inputs: the plain value plus the masks d (first-order
/// dependence) and n (inputs in a nonzero second derivative). Supports the operations and
/// elementary functions that Dual supports, so any model or bounder written for duals runs.
template <int N>
struct Trace {
  double v = 0;
  std::bitset<N> d, n;

  Trace() = default;
  template <class S, class = std::enable_if_t<std::is_arithmetic_v<S>>>
  Trace(S x) : v(static_cast<double>(x)) {}  // NOLINT(google-explicit-constructor)

  static Trace variable(double x, int i) {
    Trace r(x);
    r.d.set(i);
    return r;
  }
  explicit operator double() const { return v; }

  Trace& operator+=(const Trace& b) {
    v += b.v;
    d |= b.d;
    n |= b.n;
    return *this;
  }
  Trace& operator-=(const Trace& b) {
    v -= b.v;
    d |= b.d;
    n |= b.n;
    return *this;
  }
  // (ab)'' = a'' b + a' b'^T + b' a'^T + a b''.
  Trace& operator*=(const Trace& b) {
    n |= b.n;
    if (b.d.any()) n |= d;
    if (d.any()) n |= b.d;
    d |= b.d;
    v *= b.v;
    return *this;
  }
  // a / b = a (1/b) with d(1/b) = db, n(1/b) = nb | db.
  Trace& operator/=(const Trace& b) {
    n |= b.n;
    if (b.d.any()) n |= d | b.d;
    d |= b.d;
    v /= b.v;
    return *this;
  }
};

#define TUBEMPC_TRACE_BINARY(op, opassign)                                     \
  template <int N>                                                             \
  Trace<N> operator op(Trace<N> a, const Trace<N>& b) {                        \
    return a opassign b;                                                       \
  }                                                                            \
  template <int N, class S, class = std::enable_if_t<std::is_arithmetic_v<S>>> \
  Trace<N> operator op(Trace<N> a, const S& b) {                               \
    return a opassign Trace<N>(b);                                             \
  }                                                                            \
  template <int N, class S, class = std::enable_if_t<std::is_arithmetic_v<S>>> \
  Trace<N> operator op(const S& a, const Trace<N>& b) {                        \
    return Trace<N>(a) opassign b;                                             \
  }
TUBEMPC_TRACE_BINARY(+, +=)
TUBEMPC_TRACE_BINARY(-, -=)
TUBEMPC_TRACE_BINARY(*, *=)
TUBEMPC_TRACE_BINARY(/, /=)
#undef TUBEMPC_TRACE_BINARY

template <int N>
Trace<N> operator-(Trace<N> a) {
  a.v = -a.v;
  return a;
}
template <int N>
Trace<N> operator+(const Trace<N>& a) {
  return a;
}

#define TUBEMPC_TRACE_COMPARE(op)                                              \
  template <int N>                                                             \
  bool operator op(const Trace<N>& a, const Trace<N>& b) {                     \
    return a.v op b.v;                                                         \
  }                                                                            \
  template <int N, class S, class = std::enable_if_t<std::is_arithmetic_v<S>>> \
  bool operator op(const Trace<N>& a, const S& b) {                            \
    return a.v op static_cast<double>(b);                                      \
  }                                                                            \
  template <int N, class S, class = std::enable_if_t<std::is_arithmetic_v<S>>> \
  bool operator op(const S& a, const Trace<N>& b) {                            \
    return static_cast<double>(a) op b.v;                                      \
  }
TUBEMPC_TRACE_COMPARE(<)
TUBEMPC_TRACE_COMPARE(<=)
TUBEMPC_TRACE_COMPARE(>)
TUBEMPC_TRACE_COMPARE(>=)
TUBEMPC_TRACE_COMPARE(==)
TUBEMPC_TRACE_COMPARE(!=)
#undef TUBEMPC_TRACE_COMPARE

// A smooth nonlinear function of a: same first-order dependence, every input of a may now
// appear in a second derivative.
template <int N>
Trace<N> nonlinear(const Trace<N>& a, double value) {
  Trace<N> r(value);
  r.d = a.d;
  r.n = a.n | a.d;
  return r;
}

template <int N>
Trace<N> sin(const Trace<N>& a) {
  return nonlinear(a, std::sin(a.v));
}
template <int N>
Trace<N> cos(const Trace<N>& a) {
  return nonlinear(a, std::cos(a.v));
}
template <int N>
Trace<N> tan(const Trace<N>& a) {
  return nonlinear(a, std::tan(a.v));
}
template <int N>
Trace<N> exp(const Trace<N>& a) {
  return nonlinear(a, std::exp(a.v));
}
template <int N>
Trace<N> log(const Trace<N>& a) {
  return nonlinear(a, std::log(a.v));
}
template <int N>
Trace<N> sqrt(const Trace<N>& a) {
  return nonlinear(a, std::sqrt(a.v));
}
template <int N>
Trace<N> pow(const Trace<N>& a, double p) {
  return nonlinear(a, std::pow(a.v, p));
}
template <int N>
Trace<N> atan(const Trace<N>& a) {
  return nonlinear(a, std::atan(a.v));
}
template <int N>
Trace<N> tanh(const Trace<N>& a) {
  return nonlinear(a, std::tanh(a.v));
}
// Dual's abs is a or -a (piecewise linear): no new second-order dependence.
template <int N>
Trace<N> abs(const Trace<N>& a) {
  return a.v < 0.0 ? -a : a;
}
template <int N>
bool isfinite(const Trace<N>& a) {
  return std::isfinite(a.v);
}

/// Positions of the set bits of m, in increasing order; returns their number.
template <int N, std::size_t K>
int setBits(const std::bitset<N>& m, std::array<int, K>& out, int limit = N) {
  int c = 0;
  for (int i = 0; i < limit; ++i)
    if (m.test(i)) out[c++] = i;
  return c;
}

/// Packed index of (i, j) (sym_pack.hpp) and its inverse, as tables.
template <int NX>
struct SymTables {
  static constexpr int nQ = symSize(NX);
  std::array<int, NX * NX> idx{};
  std::array<int, nQ> row{}, colm{};
  constexpr SymTables() {
    for (int i = 0; i < NX; ++i)
      for (int j = 0; j < NX; ++j) idx[i * NX + j] = symIndex(NX, i, j);
    for (int i = 0; i < NX; ++i)
      for (int j = i; j < NX; ++j) {
        row[symIndex(NX, i, j)] = i;
        colm[symIndex(NX, i, j)] = j;
      }
  }
  constexpr int at(int i, int j) const { return idx[i * NX + j]; }
};

}  // namespace jacobian_detail
}  // namespace tubempc

namespace Eigen {
template <int N>
struct NumTraits<tubempc::jacobian_detail::Trace<N>> : NumTraits<double> {
  using Real = tubempc::jacobian_detail::Trace<N>;
  using NonInteger = tubempc::jacobian_detail::Trace<N>;
  using Nested = tubempc::jacobian_detail::Trace<N>;
  using Literal = tubempc::jacobian_detail::Trace<N>;
  enum {
    IsComplex = 0,
    IsInteger = 0,
    IsSigned = 1,
    RequireInitialization = 1,
    ReadCost = 3,
    AddCost = 3,
    MulCost = 3
  };
};
}  // namespace Eigen

namespace tubempc {

/// A bounder whose Omega depends on the same entries of (q, Q) wherever it is valid (no branch
/// changes the dependence, only values) declares `static constexpr bool kFixedDependence =
/// true;`. TubeJacobian then traces it once, not at every evaluation.
template <class B>
concept FixedDependenceBounder = requires {
  requires B::kFixedDependence;
};

/// A bounder whose omega<Dual<double, C>> has omega<double>'s values as its value part, bit for
/// bit, declares `static constexpr bool kDualValues = true;`: one dual pass then gives both.
template <class B>
concept DualValuedBounder = requires {
  requires B::kDualValues;
};

template <class Dyn>
class TubeJacobian {
 public:
  using Model = std::decay_t<decltype(std::declval<const Dyn&>().model())>;
  using Bounder = std::decay_t<decltype(std::declval<const Dyn&>().bounder())>;
  using Layout = typename Dyn::Layout;
  static constexpr int nx = Dyn::nx, nu = Dyn::nu, nw = Dyn::nw;
  static constexpr int nQ = Dyn::nQ, nz = Dyn::nz, nv = Dyn::nv;
  static constexpr int nxw = nx + nw;  ///< inputs of f: (x, w)
  static constexpr int nb = nx + nQ;   ///< inputs of the bounder: (q, vech Q) = z
  static constexpr int kChunk = 8;     ///< dual directions per pass beyond small cases

  static_assert(!Dyn::kStateGain, "a G(x) model's tube Jacobian is DualTubeJacobian");

  explicit TubeJacobian(const Dyn& dyn) : dyn_(dyn) {
    const auto& G = dyn_.model().system().G;
    for (int i = 0; i < nu; ++i) {
      gNnz_[i] = 0;
      for (int r = 0; r < nx; ++r)
        if (G(r, i) != 0.0) gRows_[i][gNnz_[i]++] = r;
    }
    // The inputs in nonzero second derivatives of f: the structured linearisation's nonlinear
    // directions. Its structural tracer (pair_trace.hpp) and the Trace above add the same
    // inputs operation by operation, and a traceable f has no branches: the set is the one
    // traceModel() finds at every point.
    const auto& lin = dyn_.linearization();
    if (lin.structured()) {
      nfd_ = lin.nonlinearDirections();
      nfx_ = lin.nonlinearStateDirections();
      for (int k = 0; k < nfd_; ++k) fdirs_[k] = lin.direction(k);
      fFixed_ = true;
    }
    // A bounder of fixed dependence: traced once, at the first of a few points where it is
    // valid (TubeOcp also offers its reference point, fixBounderPattern()).
    for (const double c : {1.0, 0.5, 0.1, 0.0, 2.0, -0.5, -1.0})
      if (fixBounderPattern(Layout::packState(Vec<nx>(Vec<nx>::Constant(c)),
                                              Mat<nx, nx>(1e-4 * Mat<nx, nx>::Identity()))))
        break;
  }

  /// For a FixedDependenceBounder: traces Omega's dependence at z, if the bounder is valid there
  /// and it is not known yet, and uses it at every eval() from then on (set-up only). Returns
  /// whether the dependence is fixed.
  bool fixBounderPattern(const Vec<nz>& z) {
    if constexpr (FixedDependenceBounder<Bounder>) {
      if (bFixed_) return true;
      const Vec<nx> q = z.template head<nx>();
      Mat<nx, nx> Q, Om;
      unpackSym<nx>(z.template tail<nQ>(), Q);
      bFixed_ = traceBounder(q, Q, Om, bdirs_, nbd_);
      return bFixed_;
    } else {
      (void)z;
      return false;
    }
  }

  const Dyn& tubeDynamics() const { return dyn_; }

  /// The nz x (nz + nv) pattern (1.0 / 0.0) of the entries of J that eval() can make nonzero,
  /// from the dependence traces of f and Omega at z (set-up: allocates). The traces record
  /// which inputs a value depends on, not the values, so the pattern holds at every point
  /// where f and the bounder branch into the same dependence: true of every shipped model and
  /// bounder (their branches change values only; the automatic bounder reports a fixed
  /// dependence). Where the bounder is not valid at z, its part is dense.
  Eigen::MatrixXd sparsity(const Vec<nz>& z) const {
    using jacobian_detail::Trace;
    const auto& sys = dyn_.model().system();
    Eigen::MatrixXd P = Eigen::MatrixXd::Zero(nz, nz + nv);
    const Vec<nx> q = z.template head<nx>();
    Mat<nx, nx> Q;
    unpackSym<nx>(z.template tail<nQ>(), Q);
    // f: first-order (d) and second-order (n) dependence of each output.
    using TF = Trace<nxw>;
    Vec<nx, TF> xt, out;
    Vec<nw, TF> wt;
    for (int i = 0; i < nx; ++i) xt(i) = TF::variable(q(i), i);
    for (int i = 0; i < nw; ++i) wt(i) = TF::variable(sys.W.q(i), nx + i);
    dyn_.model().template f<TF>(xt, wt, out);
    const auto sym = [&](int r, int s, int col) { P(nx + kSym.at(r, s), col) = 1.0; };
    // Acl = A - G K: A's dependence, and G's rows in full.
    Eigen::Matrix<bool, nx, nx> acl = Eigen::Matrix<bool, nx, nx>::Constant(false);
    for (int i = 0; i < nx; ++i)
      for (int j = 0; j < nx; ++j) {
        acl(i, j) = out(i).d.test(j) || (sys.G.row(i).array() != 0.0).any();
        if (out(i).d.test(j)) P(i, j) = 1.0;  // centre rows: A
      }
    for (int l = 0; l < nu; ++l)
      for (int t = 0; t < gNnz_[l]; ++t) {
        const int r = gRows_[l][t];
        P(r, nz + Layout::kUx + l) = 1.0;  // G
        for (int j = 0; j < nx; ++j)
          for (int s = 0; s < nx; ++s) sym(r, s, nz + Layout::kIndex(l, j));  // K
      }
    for (int k = 0; k < nQ; ++k)
      P(nx + k, nz + Layout::kLambda) = P(nx + k, nz + Layout::kKappa) = 1.0;
    for (int a = 0; a < nx; ++a)
      for (int b = a; b < nx; ++b) {
        const int col = nx + kSym.at(a, b);
        sym(a, b, col);  // c E_ab
        for (int i = 0; i < nx; ++i) {
          if (acl(i, a)) sym(i, b, col);
          if (acl(i, b)) sym(i, a, col);
        }
      }
    // q_j through A(q), B(q): rows (i, s) of the outputs i with q_j in a second derivative.
    for (int i = 0; i < nx; ++i)
      for (int j = 0; j < nx; ++j)
        if (out(i).n.test(j))
          for (int s = 0; s < nx; ++s) sym(i, s, j);
    // Omega: the traced dependence of each entry, dense where the bounder is not valid at z.
    using TB = Trace<nb>;
    Vec<nx, TB> qb;
    Mat<nx, nx, TB> Qb, Omb;
    for (int i = 0; i < nx; ++i) qb(i) = TB::variable(q(i), i);
    for (int i = 0; i < nx; ++i)
      for (int j = i; j < nx; ++j) {
        Qb(i, j) = TB::variable(Q(i, j), nx + kSym.at(i, j));
        Qb(j, i) = Qb(i, j);
      }
    const bool valid = dyn_.bounder().template omega<TB>(qb, Qb, Omb);
    for (int r = 0; r < nx; ++r)
      for (int s = r; s < nx; ++s)
        for (int d = 0; d < nb; ++d)
          if (!valid || Omb(r, s).d.test(d)) sym(r, s, d);
    return P;
  }

  /// zdot = F(z, v) and J = [dF/dz dF/dv] (nz x (nz + nv), any outer stride). Returns false
  /// where F is undefined (the bounder is not valid); zdot and J are then unspecified.
  bool eval(const Vec<nz>& z, const Vec<nv>& v, Vec<nz>& zdot,
            Eigen::Ref<Eigen::MatrixXd> J) const {
    eigen_assert(J.rows() == nz && J.cols() == nz + nv);
    const Model& m = dyn_.model();
    const auto& sys = m.system();
    const Vec<nx> q = z.template head<nx>();
    Mat<nx, nx> Q;
    unpackSym<nx>(z.template tail<nQ>(), Q);
    const double lam = v(Layout::kLambda), kap = v(Layout::kKappa);
    const Vec<nw> qw = sys.W.q;

    // Omega and the inputs it depends on: the fixed ones found at construction, or traced here.
    Mat<nx, nx> Om;
    std::array<int, nb> bdirsLocal;
    const int* bdirs = bdirs_.data();
    int nbd = nbd_;
    // dOm: one dual pass's derivatives. A bounder whose dual values are its double values
    // (DualValuedBounder) gives Omega from the first pass, whose derivatives are kept for the end.
    std::array<double, nQ * kChunk> dOm;
    bool haveFirst = false;
    if (bFixed_) {
      if constexpr (DualValuedBounder<Bounder>) haveFirst = nbd > 0;
      if (haveFirst) {
        if (!bounderDuals(q, Q, bdirs, nbd, &Om, dOm.data())) return false;
      } else if (!dyn_.bounder().template omega<double>(q, Q, Om)) {
        return false;
      }
    } else {
      if (!traceBounder(q, Q, Om, bdirsLocal, nbd)) return false;
      bdirs = bdirsLocal.data();
    }

    // f, A, B (the structured linearisation rhs() uses), and the inputs in nonzero second
    // derivatives of f (the structured linearisation's nonlinear directions, or traced here).
    Mat<nx, nx> A;
    Mat<nx, nw> B;
    Vec<nx> fx;
    dyn_.template linearizeAt<double>(q, A, B, &fx);
    std::array<int, nxw> fdirsLocal;
    const int* fdirs = fdirs_.data();
    int nfd = nfd_, nfx = nfx_;
    if (!fFixed_) {
      traceModel(q, qw, fdirsLocal, nfd, nfx);
      fdirs = fdirsLocal.data();
    }

    // Every column is written whole: zeros by column (contiguous, unlike Ref's setZero, which
    // runs entry by entry), then the structural entries.
    for (int col = 0; col < nz + nv; ++col) std::fill_n(J.col(col).data(), nz, 0.0);
    // Values: TubeDynamics' own kernel on the same inputs (omega<double>'s values, by the
    // tracer, omega<double> itself or an equal dual value part, and rhs()'s linearisation), so
    // that zdot is bitwise rhs<double>'s: integrators see one function with or without J.
    typename Dyn::template Terms<double> terms;
    dyn_.template rate<double>(fx, A, B, Om, Q, v, zdot, terms);
    const Mat<nx, nx>& Acl = terms.Acl;
    const Mat<nw, nx>& W = terms.W;
    const double c = 1.0 / lam + 1.0 / kap;
    // Centre rows.
    J.template block<nx, nx>(0, 0) = A;
    J.template block<nx, nu>(0, nz + Layout::kUx) = sys.G;

    // d/dlambda, d/dkappa.
    const double il2 = 1.0 / (lam * lam), ik2 = 1.0 / (kap * kap);
    double* const jl = J.col(nz + Layout::kLambda).data() + nx;
    double* const jk = J.col(nz + Layout::kKappa).data() + nx;
    for (int r = 0, k = 0; r < nx; ++r)
      for (int s = r; s < nx; ++s, ++k) {
        jl[k] = terms.BWB(k) - il2 * Q(r, s);
        jk[k] = Om(r, s) - ik2 * Q(r, s);
      }

    // The sums below add into zeros, each entry once but the ones noted, so a T1 entry
    // T1(i, i) counted twice in T1 + T1^T is added twice: (0 + t) + t = 0 + 2 t exactly.
    // d/dK_ij: T1 = -(G e_i)(Q e_j)^T, dQ' = T1 + T1^T; G's nonzeros are fixed. The entries
    // (r, r') of two rows of G take both rows' terms, in the order of the rows.
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j < nx; ++j) {
        double* const jc = J.col(nz + Layout::kIndex(i, j)).data() + nx;
        const double* const qj = Q.col(j).data();
        for (int t = 0; t < gNnz_[i]; ++t) {
          const int r = gRows_[i][t];
          const int* const row = symRow(r);
          const double g = -sys.G(r, i);
          for (int s = 0; s < nx; ++s) jc[row[s]] += g * qj[s];
          jc[row[r]] += g * qj[r];
        }
      }

    // d/dQ_ab: T1 = Acl E_ab, dQ' = T1 + T1^T + c E_ab (+ bounder terms below): the terms of
    // column a of Acl along row b of dQ', of column b along row a. Only entry (a, b) takes
    // two, Acl(a, a) then Acl(b, b), as the sums by i took them.
    for (int a = 0, col = nx; a < nx; ++a)
      for (int b = a; b < nx; ++b, ++col) {
        double* const jc = J.col(col).data() + nx;
        const double* const aa = Acl.col(a).data();
        const int* const ra = symRow(a);
        if (a == b) {
          for (int i = 0; i < nx; ++i) jc[ra[i]] += aa[i];
          jc[ra[a]] += aa[a];
        } else {
          const double* const ab = Acl.col(b).data();
          const int* const rb = symRow(b);
          for (int i = 0; i < nx; ++i) jc[rb[i]] += aa[i];
          jc[rb[b]] += aa[b];
          for (int i = 0; i < nx; ++i) jc[ra[i]] += ab[i];
          jc[ra[a]] += ab[a];
        }
        jc[col - nx] += c;
      }

    // d/dq_j through A(q) and B(q): second derivatives of f along the traced directions.
    if (nfx > 0) {
      if (nfd <= 2)
        modelPass<2, 2>(q, qw, Q, W, lam, fdirs, nfx, fdirs, nfd, J);
      else if (nfd <= 4)
        modelPass<4, 4>(q, qw, Q, W, lam, fdirs, nfx, fdirs, nfd, J);
      else if (nfd <= kChunk)
        modelPass<kChunk, kChunk>(q, qw, Q, W, lam, fdirs, nfx, fdirs, nfd, J);
      else
        for (int off = 0; off < nfx; off += kChunk)
          modelPass<kChunk, nxw>(q, qw, Q, W, lam, fdirs + off, std::min(kChunk, nfx - off), fdirs,
                                 nfd, J);
    }

    // kappa dOmega/dz along the traced directions, last (the sums' order of the full dual).
    for (int off = 0; off < nbd;) {
      const int cnt = chunkCount(nbd - off);
      if (off > 0 || !haveFirst) {
        if (!bounderDuals(q, Q, bdirs + off, nbd - off, nullptr, dOm.data())) return false;
      }
      addBounder(dOm.data(), bdirs + off, cnt, kap, J);
      off += cnt;
    }
    return true;
  }

 private:
  static constexpr jacobian_detail::SymTables<nx> kSym{};

  // The packed indices of row r of a symmetric matrix: entry (r, s) at symRow(r)[s].
  static const int* symRow(int r) { return kSym.idx.data() + r * nx; }

  bool traceBounder(const Vec<nx>& q, const Mat<nx, nx>& Q, Mat<nx, nx>& Om,
                    std::array<int, nb>& dirs, int& nd) const {
    using T = jacobian_detail::Trace<nb>;
    Vec<nx, T> qt;
    Mat<nx, nx, T> Qt, Omt;
    for (int i = 0; i < nx; ++i) qt(i) = T::variable(q(i), i);
    for (int i = 0; i < nx; ++i)
      for (int j = i; j < nx; ++j) {
        Qt(i, j) = T::variable(Q(i, j), nx + kSym.at(i, j));
        Qt(j, i) = Qt(i, j);
      }
    if (!dyn_.bounder().template omega<T>(qt, Qt, Omt)) return false;
    std::bitset<nb> used;
    for (int j = 0; j < nx; ++j)
      for (int i = 0; i < nx; ++i) {
        Om(i, j) = Omt(i, j).v;
        if (i <= j) used |= Omt(i, j).d;
      }
    nd = jacobian_detail::setBits<nb>(used, dirs);
    return true;
  }

  // fdirs: the inputs of f in any nonzero second derivative (nfd), the first nfx of them
  // states (the bits are in increasing order and states come first).
  void traceModel(const Vec<nx>& q, const Vec<nw>& qw, std::array<int, nxw>& dirs, int& nd,
                  int& ndx) const {
    using T = jacobian_detail::Trace<nxw>;
    Vec<nx, T> xt, out;
    Vec<nw, T> wt;
    for (int i = 0; i < nx; ++i) xt(i) = T::variable(q(i), i);
    for (int i = 0; i < nw; ++i) wt(i) = T::variable(qw(i), nx + i);
    dyn_.model().template f<T>(xt, wt, out);
    std::bitset<nxw> nl;
    for (int i = 0; i < nx; ++i) nl |= out(i).n;
    nd = jacobian_detail::setBits<nxw>(nl, dirs);
    ndx = 0;
    while (ndx < nd && dirs[ndx] < nx) ++ndx;
  }

  // Columns q_j, j in outer[0..no): M_j = dA/dq_j Q + lambda dB/dq_j W (W = Qw B^T),
  // dQ'/dq_j = M_j + M_j^T. Inner directions: all inputs in nonzero second derivatives.
  template <int CO, int CI>
  void modelPass(const Vec<nx>& q, const Vec<nw>& qw, const Mat<nx, nx>& Q, const Mat<nw, nx>& W,
                 double lam, const int* outer, int no, const int* inner, int ni,
                 Eigen::Ref<Eigen::MatrixXd>& J) const {
    using D1 = Dual<double, CI>;
    using D2 = Dual<D1, CO>;
    Vec<nx, D2> xd, out;
    Vec<nw, D2> wd;
    for (int i = 0; i < nx; ++i) xd(i) = D2(D1(q(i)));
    for (int i = 0; i < nw; ++i) wd(i) = D2(D1(qw(i)));
    for (int t = 0; t < ni; ++t) {
      const int k = inner[t];
      if (k < nx)
        xd(k).v.d[t] = 1.0;
      else
        wd(k - nx).v.d[t] = 1.0;
    }
    for (int p = 0; p < no; ++p) xd(outer[p]).d[p] = D1(1.0);
    dyn_.model().template f<D2>(xd, wd, out);
    for (int p = 0; p < no; ++p) {
      Mat<nx, nx> Mj;
      Mj.setZero();
      bool any = false;
      for (int i = 0; i < nx; ++i) {
        const D1& h = out(i).d[p];
        for (int t = 0; t < ni; ++t) {
          const double hv = h.d[t];
          if (hv == 0.0) continue;
          any = true;
          const int k = inner[t];
          if (k < nx)
            Mj.row(i) += hv * Q.row(k);
          else
            Mj.row(i) += (lam * hv) * W.row(k - nx);
        }
      }
      if (!any) continue;
      double* const jc = J.col(outer[p]).data() + nx;
      for (int r = 0, k = 0; r < nx; ++r)
        for (int s = r; s < nx; ++s, ++k) jc[k] += Mj(r, s) + Mj(s, r);
    }
  }

  // The dual pass size for the first of rem remaining directions, and how many it takes.
  static int chunkSize(int rem) { return rem <= 2 ? 2 : rem <= 4 ? 4 : kChunk; }
  static int chunkCount(int rem) { return rem <= 4 ? rem : std::min(rem, kChunk); }

  // dOmega/dz_d for the directions d in dirs[0..nd) (z = (q, vech Q)) into dOm (packed
  // entry k of vech Omega, direction t: dOm[k * kChunk + t]); Omega's values into *Om if given.
  template <int C>
  bool bounderDuals(const Vec<nx>& q, const Mat<nx, nx>& Q, const int* dirs, int nd,
                    Mat<nx, nx>* Om, double* dOm) const {
    using D = Dual<double, C>;
    Vec<nx, D> qd;
    Mat<nx, nx, D> Qd, Omd;
    for (int i = 0; i < nx; ++i) qd(i) = D(q(i));
    for (int j = 0; j < nx; ++j)
      for (int i = 0; i < nx; ++i) Qd(i, j) = D(Q(i, j));
    for (int t = 0; t < nd; ++t) {
      const int d = dirs[t];
      if (d < nx) {
        qd(d).d[t] = 1.0;
      } else {
        const int a = kSym.row[d - nx], b = kSym.colm[d - nx];
        Qd(a, b).d[t] = 1.0;
        Qd(b, a).d[t] = 1.0;
      }
    }
    if (!dyn_.bounder().template omega<D>(qd, Qd, Omd)) return false;
    for (int r = 0, k = 0; r < nx; ++r)
      for (int s = r; s < nx; ++s, ++k)
        for (int t = 0; t < nd; ++t) dOm[k * kChunk + t] = Omd(r, s).d[t];
    if (Om)
      for (int j = 0; j < nx; ++j)
        for (int i = 0; i < nx; ++i) (*Om)(i, j) = Omd(i, j).v;
    return true;
  }
  bool bounderDuals(const Vec<nx>& q, const Mat<nx, nx>& Q, const int* dirs, int nd,
                    Mat<nx, nx>* Om, double* dOm) const {
    switch (chunkSize(nd)) {
      case 2:
        return bounderDuals<2>(q, Q, dirs, nd, Om, dOm);
      case 4:
        return bounderDuals<4>(q, Q, dirs, nd, Om, dOm);
      default:
        return bounderDuals<kChunk>(q, Q, dirs, chunkCount(nd), Om, dOm);
    }
  }
  // J(., d) += kappa dOmega/dz_d over the nonzero derivatives of one pass.
  static void addBounder(const double* dOm, const int* dirs, int nd, double kap,
                         Eigen::Ref<Eigen::MatrixXd>& J) {
    std::array<double*, kChunk> jc;
    for (int t = 0; t < nd; ++t) jc[t] = J.col(dirs[t]).data() + nx;
    for (int k = 0; k < nQ; ++k)
      for (int t = 0; t < nd; ++t)
        if (const double o = dOm[k * kChunk + t]; o != 0.0) jc[t][k] += kap * o;
  }

  Dyn dyn_;
  std::array<std::array<int, nx>, nu> gRows_{};  ///< nonzero rows of each column of G
  std::array<int, nu> gNnz_{};
  // The fixed second-order directions of f (fFixed_) and first-order ones of Omega (bFixed_);
  // traced at every eval() where not fixed.
  bool fFixed_ = false, bFixed_ = false;
  std::array<int, nxw> fdirs_{};
  int nfd_ = 0, nfx_ = 0;
  std::array<int, nb> bdirs_{};
  int nbd_ = 0;
};

}  // namespace tubempc
