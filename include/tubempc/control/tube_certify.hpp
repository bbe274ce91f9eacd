// Certification before publishing (spec section 5, issue 4): the RTI's linearised prediction
// is not the tube, so the tube is re-integrated from (x_hat, eps I) with the controls the RTI
// returned, by RK4 on a grid of m steps per hold interval (h = dt / m, 1 ms by default), and
// checked on that grid together with the linear interpolation the low level uses in between
// (control/published_tube.hpp):
//   - Q positive definite at every grid node (then also every convex combination);
//   - (7) at every node: u_x and K are constant on an interval and K Q K^T is linear along a
//     segment, so its larger end bounds it: the nodes certify the segments exactly;
//   - (10) per segment: max(C^T q_a, C^T q_b) + sqrt(max(C^T Q_a C, C^T Q_b C)) <= c, which
//     bounds C^T q + sqrt(C^T Q C) at every interpolated point.
// The certified samples are written straight into the PublishedTube. No allocation.
#pragma once
#include <Eigen/Cholesky>
#include <cmath>

#include "tubempc/control/published_tube.hpp"
#include "tubempc/integrator/rk4.hpp"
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
  int interval = -1, node = -1;   ///< where the first failure occurred
};

/// Re-integrates the tube from z0 with `controls` (N entries, each nv) on the grid of `out`
/// (out.perInterval() RK4 steps per interval of length dt), checks it and fills `out` (t0,
/// id). `tol` absorbs round-off in the checks.
template <class Dyn, class Controls>
CertifyReport certifyTube(const Dyn& dyn, const Vec<Dyn::nz>& z0, const Controls& controls, int N,
                          double dt, double t0, std::uint64_t id,
                          PublishedTube<Dyn::nx, Dyn::nu>& out, double tol = 1e-9) {
  constexpr int nx = Dyn::nx, nu = Dyn::nu, nz = Dyn::nz, nv = Dyn::nv;
  using Layout = typename Dyn::Layout;
  CertifyReport rep;
  auto fail = [&](CertifyStatus s, int k, int j) {
    rep.status = s;
    rep.interval = k;
    rep.node = j;
    return rep;
  };
  if (!out.reset(t0, dt, N, id)) return fail(CertifyStatus::Capacity, -1, -1);
  const auto& sys = dyn.model().system();
  const int m = out.perInterval();
  const double h = dt / m;
  Vec<nz> z = z0, zn;
  Mat<nx, nx> Q;
  Mat<nu, nx> K;
  for (int k = 0; k < N; ++k) {
    const Vec<nv> v = controls[k];
    const Vec<nu> ux = v.template segment<nu>(Layout::kUx);
    Layout::unpackK(v, K);
    const auto F = [&](const Vec<nz>& zz, Vec<nz>& zd) {
      return dyn.template rhs<double>(zz, v, zd);
    };
    for (int j = 0; j <= m; ++j) {
      if (j > 0) {
        if (!rk4Step<nz>(F, z, h, zn)) return fail(CertifyStatus::IntegrationFailed, k, j);
        z = zn;
      }
      if (!z.allFinite()) return fail(CertifyStatus::IntegrationFailed, k, j);
      unpackSym<nx>(z.template tail<Dyn::nQ>(), Q);
      const Vec<nx> q = z.template head<nx>();
      auto& smp = out.sample(k, j);
      if (!prepareFeedback<nx, nu>(q, Q, ux, K, sys.G, smp))
        return fail(CertifyStatus::NotPositiveDefinite, k, j);
      out.shape(k, j) = Q;
      // (7): M = K Q K^T is prepared; its diagonal is K_i Q K_i^T.
      for (int i = 0; i < nu; ++i) {
        const double s = std::sqrt(std::max(smp.M(i, i), 0.0));
        const double ex = std::max(ux(i) + s - sys.U.hi(i), sys.U.lo(i) - (ux(i) - s));
        rep.worstInput = std::max(rep.worstInput, ex);
        if (!(ex <= tol)) return fail(CertifyStatus::InputBound, k, j);
      }
      // (10) on the segment ending here.
      if (j > 0) {
        const auto& a = out.sample(k, j - 1);
        const auto& Qa = out.shape(k, j - 1);
        for (int r = 0; r < sys.X.count(); ++r) {
          const Vec<nx> C = sys.X.C.col(r);
          const double lin = std::max(C.dot(a.q), C.dot(q));
          const double quad = std::max(C.dot(Qa * C), C.dot(Q * C));
          const double ex = lin + std::sqrt(std::max(quad, 0.0)) - sys.X.c(r);
          rep.worstState = std::max(rep.worstState, ex);
          if (!(ex <= tol)) return fail(CertifyStatus::StateConstraint, k, j);
        }
      }
    }
  }
  return rep;
}

}  // namespace tubempc
