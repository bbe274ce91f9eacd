// The tube the high level hands to the low level: feedback samples of a certified tube on a
// uniform grid of step h starting at absolute time t0. Between two grid points the low level
// interpolates every prepared quantity linearly (q, u_x, M = K Q K^T and G^T Q^-1); u_x and K
// are constant inside a hold interval and the grid is aligned with the intervals, so M is then
// exactly K Q_theta K^T for the interpolated Q_theta, and (7) checked at both ends of each
// grid segment keeps E(u_x, M) inside U along the segment (sqrt of a linear function is
// bounded by its larger end value). Fixed capacity: publishing and evaluating never allocate.
#pragma once
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "tubempc/control/boundary_feedback.hpp"

namespace tubempc {

template <int NX, int NU>
class PublishedTube {
 public:
  using Sample = FeedbackSample<NX, NU>;

  PublishedTube() = default;
  /// Room for `intervals` hold intervals of `perInterval` grid segments each (allocates
  /// here, never afterwards). Interval k holds perInterval + 1 samples, its two ends
  /// included, so the jump of u_x and K at an interval boundary is kept.
  PublishedTube(int intervals, int perInterval)
      : m_(perInterval),
        cap_(intervals),
        s_(static_cast<std::size_t>(intervals * (perInterval + 1))),
        Q_(s_.size(), Mat<NX, NX>::Zero()) {}

  int capacityIntervals() const { return cap_; }
  int perInterval() const { return m_; }
  int intervals() const { return n_; }
  double t0() const { return t0_; }
  double dt() const { return dt_; }
  double h() const { return dt_ / m_; }
  /// The last instant the tube covers.
  double tEnd() const { return t0_ + dt_ * n_; }
  bool valid() const { return n_ >= 1; }
  bool covers(double t) const { return valid() && t >= t0_ - 1e-12 && t <= tEnd() + 1e-12; }
  std::uint64_t id() const { return id_; }

  /// Starts a new tube of `intervals` hold intervals of length dt at absolute time t0; fill
  /// it with sample(k, j). False when it does not fit.
  bool reset(double t0, double dt, int intervals, std::uint64_t id) {
    if (intervals < 1 || intervals > cap_ || !(dt > 0)) return false;
    t0_ = t0;
    dt_ = dt;
    n_ = intervals;
    id_ = id;
    return true;
  }
  /// Grid sample j (0..perInterval) of interval k.
  const Sample& sample(int k, int j) const { return s_[index(k, j)]; }
  Sample& sample(int k, int j) { return s_[index(k, j)]; }
  /// The tube's shape matrix at grid sample j of interval k (for monitoring and figures).
  const Mat<NX, NX>& shape(int k, int j) const { return Q_[index(k, j)]; }
  Mat<NX, NX>& shape(int k, int j) { return Q_[index(k, j)]; }

  /// The interpolated centre and shape at absolute time t (same interpolation as at()).
  void tubeAt(double t, Vec<NX>& q, Mat<NX, NX>& Q) const {
    int k, j;
    double th;
    locate(t, k, j, th);
    q = s_[index(k, j)].q + th * (s_[index(k, j + 1)].q - s_[index(k, j)].q);
    Q = Q_[index(k, j)] + th * (Q_[index(k, j + 1)] - Q_[index(k, j)]);
  }

  /// The linearly interpolated sample at absolute time t (clamped to the covered range).
  void at(double t, Sample& out) const {
    int k, j;
    double th;
    locate(t, k, j, th);
    const Sample& a = s_[index(k, j)];
    const Sample& b = s_[index(k, j + 1)];
    out.q = a.q + th * (b.q - a.q);
    out.ux = a.ux + th * (b.ux - a.ux);
    out.M = a.M + th * (b.M - a.M);
    out.GtQinv = a.GtQinv + th * (b.GtQinv - a.GtQinv);
    out.zeroTol = std::max(a.zeroTol, b.zeroTol);
  }

  /// (x - q)^T Q^-1 (x - q) of the interpolated tube at absolute time t (<= 1: inside), with
  /// g = Q^-1 (x - q); +inf (and g = 0) when the interpolated Q is not positive definite.
  double ratio(double t, const Vec<NX>& x, Vec<NX>& g) const {
    Vec<NX> q;
    Mat<NX, NX> Q;
    tubeAt(t, q, Q);
    const Eigen::LLT<Mat<NX, NX>> llt(Q);
    if (llt.info() != Eigen::Success) {
      g.setZero();
      return INFINITY;
    }
    const Vec<NX> d = x - q;
    g = llt.solve(d);
    return d.dot(g);
  }

  /// mu of the tube at absolute time t and state x.
  MuStatus feedback(double t, const Vec<NX>& x, Vec<NU>& u, Sample& scratch) const {
    at(t, scratch);
    return mu(scratch, x, u);
  }

 private:
  void locate(double t, int& k, int& j, double& th) const {
    const double r = std::max(0.0, (t - t0_) / dt_);
    k = std::min(static_cast<int>(r), n_ - 1);
    const double loc = std::clamp((r - k) * m_, 0.0, static_cast<double>(m_));
    j = std::min(static_cast<int>(loc), m_ - 1);
    th = loc - j;
  }
  std::size_t index(int k, int j) const { return static_cast<std::size_t>(k * (m_ + 1) + j); }
  int m_ = 1, cap_ = 0, n_ = 0;
  std::vector<Sample> s_;
  std::vector<Mat<NX, NX>> Q_;
  double t0_ = 0.0, dt_ = 1.0;
  std::uint64_t id_ = 0;
};

}  // namespace tubempc
