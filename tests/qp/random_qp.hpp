// Random dense QPs with a known optimum (built from chosen KKT data) or a planted
// infeasibility, and an independent KKT checker using the documented sign convention.
#pragma once
#include <algorithm>
#include <cmath>
#include <random>

#include "tubempc/qp/dense_qp.hpp"

namespace tubempc::qptest {

struct RandomQpSpec {
  int nv = 10, nc = 20;
  double cond = 1e2;            ///< condition number of H
  double eqFraction = 0.1;      ///< share of equality rows / fixed variables
  double activeFraction = 0.3;  ///< share of the remaining constraints active at x*
  double boundFraction = 0.7;   ///< share of the variables with (some) bounds
  double weakFraction = 0.1;    ///< share of active constraints with a zero multiplier
  int maxActive = -1;           ///< cap on active + equality constraints (-1: nv)
};

/// A problem plus the optimum it was built around.
struct PlantedQp {
  DenseQp qp;
  VecX xStar;
  PlantedQp(int nv, int nc) : qp(nv, nc), xStar(VecX::Zero(nv)) {}
};

inline MatXX randomOrthogonal(int n, std::mt19937_64& rng) {
  // Gram-Schmidt, applied twice per column, on a Gaussian matrix (Haar-distributed Q).
  std::normal_distribution<double> N(0.0, 1.0);
  MatXX Q(n, n);
  for (int j = 0; j < n; ++j) {
    VecX v(n);
    for (int i = 0; i < n; ++i) v(i) = N(rng);
    for (int pass = 0; pass < 2; ++pass)
      for (int k = 0; k < j; ++k) v -= Q.col(k).dot(v) * Q.col(k);
    Q.col(j) = v / v.norm();
  }
  return Q;
}

/// Symmetric positive definite with eigenvalues log-spaced over [s / cond, s], s random.
inline MatXX randomSpd(int n, double cond, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const MatXX Q = randomOrthogonal(n, rng);
  VecX lam(n);
  const double scale = std::pow(10.0, -1.0 + 3.0 * U(rng));
  for (int i = 0; i < n; ++i) {
    const double t = n == 1 ? 0.0 : (i == 0 ? 0.0 : (i == n - 1 ? 1.0 : U(rng)));
    lam(i) = scale * std::pow(cond, -t);
  }
  MatXX H = Q * lam.asDiagonal() * Q.transpose();
  return 0.5 * (H + H.transpose());
}

/// Feasible QP whose unique optimum is xStar (H positive definite).
inline PlantedQp randomFeasibleQp(const RandomQpSpec& sp, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const int n = sp.nv, m = sp.nc;
  PlantedQp P(n, m);
  DenseQp& qp = P.qp;
  qp.H = randomSpd(n, sp.cond, rng);
  for (int i = 0; i < n; ++i) P.xStar(i) = N(rng);
  for (int j = 0; j < m; ++j) {
    const double rowScale = std::pow(10.0, -1.0 + 2.0 * U(rng));
    for (int i = 0; i < n; ++i) qp.A(j, i) = rowScale * N(rng);
  }
  const int cap = sp.maxActive < 0 ? n : sp.maxActive;
  int used = 0;
  VecX yb = VecX::Zero(n), yc = VecX::Zero(m);
  const VecX ax = qp.A * P.xStar;
  // One constraint (bound i or row j): value v, multiplier out, bounds out.
  auto make = [&](double v, bool hasSome, double& lo, double& hi, double& y) {
    lo = -INFINITY, hi = INFINITY, y = 0.0;
    if (!hasSome) return;
    const double r = U(rng);
    const double mult = U(rng) < sp.weakFraction ? 0.0 : std::pow(10.0, -2.0 + 3.0 * U(rng));
    const int kind = static_cast<int>(U(rng) * 3);  // 0 two-sided, 1 lower only, 2 upper only
    if (r < sp.eqFraction && used < cap) {
      lo = hi = v;
      y = (U(rng) < 0.5 ? -1 : 1) * mult;
      ++used;
      return;
    }
    const bool active = U(rng) < sp.activeFraction && used < cap;
    const double gapLo = 0.1 + 2 * U(rng), gapHi = 0.1 + 2 * U(rng);
    if (active) {
      ++used;
      const bool atLower = kind == 1 || (kind == 0 && U(rng) < 0.5);
      if (atLower) {
        lo = v, hi = kind == 0 ? v + gapHi : INFINITY, y = -mult;
      } else {
        hi = v, lo = kind == 0 ? v - gapLo : -INFINITY, y = mult;
      }
    } else {
      if (kind != 2) lo = v - gapLo;
      if (kind != 1) hi = v + gapHi;
    }
  };
  for (int i = 0; i < n; ++i)
    make(P.xStar(i), U(rng) < sp.boundFraction, qp.lb(i), qp.ub(i), yb(i));
  for (int j = 0; j < m; ++j) make(ax(j), U(rng) < 0.95, qp.lbA(j), qp.ubA(j), yc(j));
  qp.g = -(qp.H * P.xStar + yb + qp.A.transpose() * yc);
  return P;
}

/// Row k of the stacked constraints [I; A] with its bounds.
struct RowView {
  VecX a;
  double lo, hi;
};
inline RowView rowOf(const DenseQp& qp, int k) {
  const int n = qp.nv();
  if (k < n) return {VecX::Unit(n, k), qp.lb(k), qp.ub(k)};
  return {qp.A.row(k - n).transpose(), qp.lbA(k - n), qp.ubA(k - n)};
}

/// Plants an infeasibility into a feasible problem; `mode` picks the mechanism.
inline void makeInfeasible(DenseQp& qp, const VecX& xStar, int mode, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const int n = qp.nv(), m = qp.nc();
  const int last = m - 1;  // row that carries the contradiction
  switch (mode % 4) {
    case 0: {
      // Farkas: a positive combination of 2-6 finite sides implies c^T x >= beta; demand
      // c^T x <= beta - delta on the last row.
      VecX c = VecX::Zero(n);
      double beta = 0;
      const int cnt = 2 + static_cast<int>(U(rng) * 5);
      int got = 0;
      for (int tries = 0; got < cnt && tries < 1000; ++tries) {
        const int k = static_cast<int>(U(rng) * (n + last));
        RowView r = rowOf(qp, k);
        const bool useLo = std::isfinite(r.lo) && (!std::isfinite(r.hi) || U(rng) < 0.5);
        if (!useLo && !std::isfinite(r.hi)) continue;
        const double w = 0.2 + U(rng);
        if (useLo)
          c += w * r.a, beta += w * r.lo;
        else
          c -= w * r.a, beta -= w * r.hi;
        ++got;
      }
      qp.A.row(last) = c.transpose();
      qp.lbA(last) = -INFINITY;
      qp.ubA(last) = beta - (0.01 + U(rng)) * (1.0 + std::abs(beta));
      break;
    }
    case 1: {
      // Two copies of one row with different equality values.
      const double v = qp.A.row(0).dot(xStar);
      qp.A.row(last) = qp.A.row(0);
      qp.lbA(0) = qp.ubA(0) = v;
      const double off = (0.01 + U(rng)) * (1.0 + std::abs(v));
      qp.lbA(last) = qp.ubA(last) = v + off;
      break;
    }
    case 2: {
      // A row that cannot reach its lower bound anywhere in the (finite) box.
      double mx = 0;
      for (int i = 0; i < n; ++i) {
        if (!std::isfinite(qp.lb(i))) qp.lb(i) = xStar(i) - 1.0;
        if (!std::isfinite(qp.ub(i))) qp.ub(i) = xStar(i) + 1.0;
        if (qp.lb(i) > qp.ub(i)) std::swap(qp.lb(i), qp.ub(i));
        const double a = qp.A(last, i);
        mx += std::max(a * qp.lb(i), a * qp.ub(i));
      }
      qp.lbA(last) = mx + (0.01 + U(rng)) * (1.0 + std::abs(mx));
      qp.ubA(last) = INFINITY;
      break;
    }
    default: {
      // Equalities that fix x_0 twice: directly and through a row.
      const int i = static_cast<int>(U(rng) * n);
      qp.lb(i) = qp.ub(i) = xStar(i);
      qp.A.row(last).setZero();
      qp.A(last, i) = 1.0 + U(rng);
      qp.lbA(last) = -INFINITY;
      qp.ubA(last) = qp.A(last, i) * (xStar(i) - 0.05 - U(rng));
      break;
    }
  }
}

/// Scaled KKT residuals of (x, y) under the documented convention.
struct Kkt {
  double stationarity = 0, primal = 0, dual = 0, complementarity = 0;
  double worst() const { return std::max({stationarity, primal, dual, complementarity}); }
};

inline Kkt kktResiduals(const DenseQp& qp, const QpSolution& s) {
  const int n = qp.nv(), m = qp.nc();
  const MatXX H = qp.H.selfadjointView<Eigen::Upper>();
  const VecX hx = H * s.x;
  const VecX aty = qp.A.transpose() * s.yConstr + s.yBound;
  Kkt k;
  const double sScale = std::max({1.0, hx.lpNorm<Eigen::Infinity>(), qp.g.lpNorm<Eigen::Infinity>(),
                                  aty.lpNorm<Eigen::Infinity>()});
  k.stationarity = (hx + qp.g + aty).lpNorm<Eigen::Infinity>() / sScale;
  const double xn = std::max(1.0, s.x.lpNorm<Eigen::Infinity>());
  const double yn = std::max(
      {1.0, s.yBound.lpNorm<Eigen::Infinity>(), m > 0 ? s.yConstr.lpNorm<Eigen::Infinity>() : 0.0});
  for (int r = 0; r < n + m; ++r) {
    const RowView row = rowOf(qp, r);
    const double v = row.a.dot(s.x), y = r < n ? s.yBound(r) : s.yConstr(r - n);
    const double an = row.a.norm();
    auto sc = [&](double b) { return 1.0 + std::abs(b) + an * xn; };
    if (std::isfinite(row.lo)) k.primal = std::max(k.primal, (row.lo - v) / sc(row.lo));
    if (std::isfinite(row.hi)) k.primal = std::max(k.primal, (v - row.hi) / sc(row.hi));
    if (y > 0) {  // upper side must exist and be tight
      if (!std::isfinite(row.hi))
        k.dual = std::max(k.dual, y / yn);
      else
        k.complementarity =
            std::max(k.complementarity, y * std::abs(row.hi - v) / (yn * sc(row.hi)));
    } else if (y < 0) {
      if (!std::isfinite(row.lo))
        k.dual = std::max(k.dual, -y / yn);
      else
        k.complementarity =
            std::max(k.complementarity, -y * std::abs(v - row.lo) / (yn * sc(row.lo)));
    }
  }
  return k;
}

inline double objective(const DenseQp& qp, const VecX& x) {
  const MatXX H = qp.H.selfadjointView<Eigen::Upper>();
  return 0.5 * x.dot(H * x) + qp.g.dot(x);
}

}  // namespace tubempc::qptest
