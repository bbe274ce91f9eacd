// Certification before publishing (method section 5): the RTI's linearised prediction
// is not the tube, so the tube is re-integrated from (x_hat, eps I) with the controls the RTI
// returned, by RK4 on a grid of m steps per hold interval (h = dt / m, 1 ms by default), and
// checked on that grid together with the linear interpolation the low level uses in between
// (control/published_tube.hpp):
//   - Q positive definite at every grid node (then also every convex combination);
//   - (7) at every node: u_x and K are constant on an interval and K Q K^T is linear along a
//     segment, so its larger end bounds it: the nodes certify the segments exactly;
//   - (10) per segment: max(C^T q_a, C^T q_b) + sqrt(max(C^T Q_a C, C^T Q_b C)) <= c, which
//     bounds C^T q + sqrt(C^T Q C) at every interpolated point.
// With a backup tail (docs/handover.md), the tube goes on past the horizon for tail.intervals
// more hold intervals with the centre input tail.input, the last interval's K and, per tail
// interval, the heuristic (lambda, kappa) of method section 4 at its start (a long tail needs
// multipliers that follow Q: Theorem 1 holds for any positive ones), and the tail is checked
// exactly like the horizon: a tube is published with its
// tail certified, or not at all, so a high level that stops publishing leaves the low level a
// certified law for the horizon plus the tail. A tube whose cross-section lies inside the
// robust invariant set at the end of the horizon or of a tail interval stops there and carries
// the set's law instead (docs/invariant.md, "The invariant set as the backup").
// The certified samples are written straight into the PublishedTube. No allocation.
#pragma once
#include <Eigen/Cholesky>
#include <array>
#include <cmath>
#include <type_traits>

#include "tubempc/control/published_tube.hpp"
#include "tubempc/integrator/rk4.hpp"
#include "tubempc/tube/heuristics.hpp"
#include "tubempc/tube/tube_dynamics.hpp"

namespace tubempc {

enum class CertifyStatus : std::uint8_t {
  Ok,
  IntegrationFailed,    ///< the tube ODE was undefined (e.g. the bounder left its domain)
  NotPositiveDefinite,  ///< Q lost positive definiteness on the grid
  InputBound,           ///< (7) violated at a grid node
  StateConstraint,      ///< (10) violated on a grid segment
  Capacity              ///< the tube does not fit the publication buffer
};

inline const char* to_string(CertifyStatus s) {
  switch (s) {
    case CertifyStatus::Ok:
      return "ok";
    case CertifyStatus::IntegrationFailed:
      return "integration failed";
    case CertifyStatus::NotPositiveDefinite:
      return "Q not positive definite";
    case CertifyStatus::InputBound:
      return "tightened input bound (7) violated";
    case CertifyStatus::StateConstraint:
      return "tube state constraint (10) violated";
    case CertifyStatus::Capacity:
      return "tube larger than the publication buffer";
  }
  return "?";
}

struct CertifyReport {
  CertifyStatus status = CertifyStatus::Ok;
  double worstInput = -INFINITY;  ///< max over nodes and inputs of the (7) excess (<= 0: ok)
  double worstState = -INFINITY;  ///< max over segments and rows of the (10) excess
  int interval = -1, node = -1;   ///< where the first failure occurred (>= N: in the tail)
  /// Ok and > 0: the intervals certified before the tube's cross-section lay inside the
  /// invariant set (N: at the horizon's end; more: after that many tail intervals); the tube
  /// carries the set from there instead of the rest of its tail.
  int setAfter = 0;
};

/// No invariant set to stop in (certifyTube's `inside`).
struct NoInvariantSet {
  template <class V, class M>
  bool operator()(const V&, const M&) const {
    return false;
  }
};

/// The backup tail appended to a certified horizon: `intervals` hold intervals with centre
/// input `input` (nu entries), the horizon's last K and heuristic (lambda, kappa) within
/// `bounds`. None when 0.
struct BackupTail {
  VecX input;
  int intervals = 0;
  int perInterval = 40;  ///< certification grid of the tail: RK4 steps per interval
  HeuristicOptions bounds;
};

namespace certify_detail {
/// C^T Q C over the nonzeros of C (a state constraint's row is mostly zeros): Eigen's Q * C
/// runs its general matrix-vector kernel at these sizes.
template <int N>
double quadForm(const Mat<N, N>& Q, const Vec<N>& C) {
  double s = 0.0;
  for (int i = 0; i < N; ++i) {
    if (C(i) == 0.0) continue;
    double qi = 0.0;
    for (int j = 0; j < N; ++j)
      if (C(j) != 0.0) qi += Q(i, j) * C(j);
    s += C(i) * qi;
  }
  return s;
}
}  // namespace certify_detail

/// Re-integrates the tube from z0 with `controls` (N entries, each nv) and then the backup
/// tail on the grid of `out` (out.perInterval(k) RK4 steps per interval of length dt: the
/// tail's grid after its first interval is coarser, its controls being constant), checks it
/// and fills `out` (t0, id). `tol`
/// absorbs round-off in the checks. `inside(q, Q)` says whether E(q, Q) lies in the robust
/// invariant set: asked at the end of the horizon and of each tail interval, the first yes
/// ends the tube there (CertifyReport::setAfter), since the set's law takes over; the tail
/// past it is neither integrated nor needed to certify (docs/invariant.md).
template <class Dyn, class Controls, class Inside = NoInvariantSet>
CertifyReport certifyTube(const Dyn& dyn, const Vec<Dyn::nz>& z0, const Controls& controls, int N,
                          double dt, double t0, std::uint64_t id,
                          PublishedTube<Dyn::nx, Dyn::nu>& out, const BackupTail& tail = {},
                          const Inside& inside = {}, double tol = 1e-9) {
  constexpr int nx = Dyn::nx, nu = Dyn::nu, nz = Dyn::nz, nv = Dyn::nv;
  using Layout = typename Dyn::Layout;
  CertifyReport rep;
  auto fail = [&](CertifyStatus s, int k, int j) {
    rep.status = s;
    rep.interval = k;
    rep.node = j;
    return rep;
  };
  if (tail.intervals > 0 && tail.input.size() != Dyn::nu)
    return fail(CertifyStatus::Capacity, -1, -1);
  if (!out.reset(t0, dt, N, tail.intervals, id)) return fail(CertifyStatus::Capacity, -1, -1);
  using Model = std::decay_t<decltype(dyn.model())>;
  if constexpr (Dyn::kStateGain) out.setInputGain(&dyn.model(), &modelInputGain<Model>);
  const auto& sys = dyn.model().system();
  Vec<nz> z = z0;
  // (10)'s terms C^T q, C^T Q C per constraint row at the last node, for the next segment
  // (a node ends one segment and starts the next): the first kRows rows, the others recomputed.
  constexpr int kRows = 32;
  std::array<double, kRows> linPrev, quadPrev;
  const int nc = sys.X.count();
  Mat<nu, nx> K;
  Vec<nv> v;
  for (int k = 0; k < N + tail.intervals; ++k) {
    if (k < N) {
      v = controls[k];
    } else {
      v.template segment<nu>(Layout::kUx) = tail.input;  // the last K stays
      Mat<nx, nx> A, Om;
      Mat<nx, Dyn::nw> B;
      const Vec<nx> q = z.template head<nx>();
      Mat<nx, nx> Q;
      unpackSym<nx>(z.template tail<Dyn::nQ>(), Q);
      linearize(dyn.model(), q, sys.W.q, A, B);
      Layout::unpackK(v, K);
      if (!dyn.template bound<double>(q, Q, Vec<nu>(tail.input), K, Om))
        return fail(CertifyStatus::IntegrationFailed, k, 0);
      v(Layout::kLambda) = heuristicLambda<nx, Dyn::nw>(B, sys.W.Q, Q, tail.bounds);
      v(Layout::kKappa) = heuristicKappa<nx>(Om, Q, tail.bounds);
    }
    const Vec<nu> ux = v.template segment<nu>(Layout::kUx);
    Layout::unpackK(v, K);
    const int m = out.perInterval(k);
    const double h = dt / m;
    const auto F = [&](const Vec<nz>& zz, Vec<nz>& zd) {
      return dyn.template rhs<double>(zz, v, zd);
    };
    for (int j = 0; j <= m; ++j) {
      if (j > 0) {
        if (!rk4Step<nz>(F, z, h, z)) return fail(CertifyStatus::IntegrationFailed, k, j);
      }
      if (!feedback_detail::allFinite<nz>(z.data()))
        return fail(CertifyStatus::IntegrationFailed, k, j);
      Mat<nx, nx>& Q = out.shape(k, j);  // unpacked in place
      unpackSym<nx>(z.template tail<Dyn::nQ>(), Q);
      const Vec<nx> q = z.template head<nx>();
      auto& smp = out.sample(k, j);
      Mat<nx, nu> G;  // G(q) for a G(x): the law reads G(x) itself (published_tube.hpp)
      dyn.template gain<double>(q, G);
      if (!prepareFeedback<nx, nu>(q, Q, ux, K, G, smp))
        return fail(CertifyStatus::NotPositiveDefinite, k, j);
      // (7): M = K Q K^T is prepared; its diagonal is K_i Q K_i^T.
      for (int i = 0; i < nu; ++i) {
        const double s = std::sqrt(std::max(smp.M(i, i), 0.0));
        const double ex = std::max(ux(i) + s - sys.U.hi(i), sys.U.lo(i) - (ux(i) - s));
        rep.worstInput = std::max(rep.worstInput, ex);
        if (!(ex <= tol)) return fail(CertifyStatus::InputBound, k, j);
      }
      // (10) on the segment ending here (node j = 0 only starts one).
      for (int r = 0; r < nc; ++r) {
        const Vec<nx> C = sys.X.C.col(r);
        const double linB = C.dot(q), quadB = certify_detail::quadForm(Q, C);
        double linA = 0, quadA = 0;
        if (j > 0 && r < kRows) {
          linA = linPrev[r];
          quadA = quadPrev[r];
        } else if (j > 0) {
          linA = C.dot(out.sample(k, j - 1).q);
          quadA = certify_detail::quadForm(out.shape(k, j - 1), C);
        }
        if (r < kRows) {
          linPrev[r] = linB;
          quadPrev[r] = quadB;
        }
        if (j == 0) continue;
        const double lin = std::max(linA, linB);
        const double quad = std::max(quadA, quadB);
        const double ex = lin + std::sqrt(std::max(quad, 0.0)) - sys.X.c(r);
        rep.worstState = std::max(rep.worstState, ex);
        if (!(ex <= tol)) return fail(CertifyStatus::StateConstraint, k, j);
      }
    }
    if (k >= N - 1 && inside(out.sample(k, m).q, out.shape(k, m))) {
      rep.setAfter = k + 1;
      return rep;
    }
  }
  return rep;
}

}  // namespace tubempc
