// The tube the high level hands to the low level: feedback samples of a certified tube on a
// uniform grid of step h starting at absolute time t0. Between two grid points the low level
// interpolates every prepared quantity linearly (q, u_x, M = K Q K^T and G^T Q^-1); u_x and K
// are constant inside a hold interval and the grid is aligned with the intervals, so M is then
// exactly K Q_theta K^T for the interpolated Q_theta, and (7) checked at both ends of each
// grid segment keeps E(u_x, M) inside U along the segment (sqrt of a linear function is
// bounded by its larger end value). A tube whose horizon ends inside the robust invariant set
// (docs/invariant.md) carries the set after the horizon instead of a backup tail: one constant
// sample, the set's law, valid for every later t (the tube is then endless). Fixed capacity:
// publishing and evaluating never allocate.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "tubempc/control/boundary_feedback.hpp"
#include "tubempc/model/system.hpp"

namespace tubempc {

/// Samples a PublishedTube holds: `intervals` of `perInterval` segments, then a tail whose
/// first interval is on that grid and the others of `tailPerInterval` segments (the
/// constructor's capacity; src/sim/memory_estimate.cpp estimates memory with it, in doubles
/// so that an absurd configuration's count cannot overflow).
template <class T>
constexpr T publishedTubeSamples(T intervals, T perInterval, T tailIntervals, T tailPerInterval) {
  return intervals * (perInterval + 1) +
         (tailIntervals > 0 ? perInterval + 1 + (tailIntervals - 1) * (tailPerInterval + 1) : 0);
}

template <int NX, int NU>
class PublishedTube {
 public:
  using Sample = FeedbackSample<NX, NU>;
  /// G(x) of a model (the first argument) into G: a state-dependent input gain.
  using GainFn = void (*)(const void*, const Vec<NX>&, Mat<NX, NU>&);

  /// A state-dependent input gain for feedback() (method section 11; set by certifyTube):
  /// the law then uses c = G(x)^T Q^-1 (x - q) with the interpolated Q. The model must
  /// outlive the tube and its copies.
  void setInputGain(const void* model, GainFn fn) {
    gainModel_ = model;
    gainFn_ = fn;
  }

  PublishedTube() = default;
  /// Room for `intervals` hold intervals of `perInterval` grid segments each, followed by
  /// a backup tail of up to `tailIntervals` intervals, the first on the horizon's grid and
  /// the others of `tailPerInterval` segments (allocates here, never afterwards). Interval k
  /// holds perInterval(k) + 1 samples, its two ends included, so the jump of u_x and K at an
  /// interval boundary is kept. The tail's first interval is fine because the jump to the
  /// tail's input bends the centre most right after it, and there the chord between two
  /// coarse samples can leave the state outside a thin tube (docs/handover.md, "60 s flights
  /// and larger disturbance sets"); further on the tube is smooth and the coarse grid suffices.
  PublishedTube(int intervals, int perInterval, int tailIntervals = 0, int tailPerInterval = 1)
      : m_(perInterval),
        mt_(tailPerInterval),
        cap_(intervals),
        capTail_(tailIntervals),
        s_(static_cast<std::size_t>(
            publishedTubeSamples(intervals, perInterval, tailIntervals, tailPerInterval))),
        Q_(s_.size(), Mat<NX, NX>::Zero()) {}

  int capacityIntervals() const { return cap_; }
  int capacityTail() const { return capTail_; }
  /// Grid segments per horizon interval; perInterval(k) for interval k (tail included).
  int perInterval() const { return m_; }
  int perInterval(int k) const { return k <= nh_ ? m_ : mt_; }
  int intervals() const { return n_; }
  /// Intervals of the optimised horizon; those after it are the certified backup tail.
  int horizonIntervals() const { return nh_; }
  /// The first instant of the backup tail (tEnd() when there is none).
  double tailStart() const { return t0_ + dt_ * nh_; }
  double t0() const { return t0_; }
  double dt() const { return dt_; }
  /// The grid step of the horizon.
  double h() const { return dt_ / m_; }
  /// The end of the horizon and tail; the invariant set, if attached, covers what follows.
  double tEnd() const { return t0_ + dt_ * n_; }
  bool valid() const { return n_ >= 1; }
  bool covers(double t) const {
    return valid() && t >= t0_ - 1e-12 && (endless_ || t <= tEnd() + 1e-12);
  }
  /// The invariant set follows tEnd() (setTerminal): every t >= t0 is covered.
  bool endless() const { return valid() && endless_; }
  /// A hold from t runs in the attached invariant set: t is after tEnd(), or at it to within
  /// round-off (locate()).
  bool inTerminal(double t) const { return endless() && pastEnd(t); }
  /// The tube has ended without the set attached but carries the set and its law
  /// (setRecovery): no guarantee from t on, until the state is inside the set; from there
  /// the set's law keeps it inside (feedback() applies it).
  bool recovering(double t) const { return valid() && recovery_ && !endless_ && pastEnd(t); }
  /// (x - q)^T Q^-1 (x - q) of the carried invariant set (<= 1: inside), g = Q^-1 (x - q);
  /// +inf (g = 0) when there is none.
  double setRatio(const Vec<NX>& x, Vec<NX>& g) const {
    if (recovery_) return ellipsoidRatio(term_.q, Qterm_, x, g);
    g.setZero();
    return INFINITY;
  }
  std::uint64_t id() const { return id_; }

  /// Starts a new tube at absolute time t0: `horizon` optimised hold intervals of length dt,
  /// then `tail` backup-tail intervals; fill it with sample(k, j). False when it does not fit.
  bool reset(double t0, double dt, int horizon, int tail, std::uint64_t id) {
    if (horizon < 1 || horizon > cap_ || tail < 0 || tail > capTail_ || !(dt > 0)) return false;
    t0_ = t0;
    dt_ = dt;
    n_ = horizon + tail;
    nh_ = horizon;
    id_ = id;
    endless_ = recovery_ = false;
    return true;
  }
  /// Attaches the invariant set E(s.q, Q) with its prepared law s after the first `after`
  /// intervals (the horizon and after - horizonIntervals() tail intervals), in place of the
  /// rest of the backup tail (the set's law outlasts any tail); the caller has checked that
  /// the cross-section there lies inside it (control/tube_certify.hpp). False, and nothing
  /// changed, when `after` is not within the horizon plus the tail.
  bool setTerminal(const Sample& s, const Mat<NX, NX>& Q, int after) {
    if (!valid() || after < nh_ || after > n_) return false;
    term_ = s;
    Qterm_ = Q;
    n_ = after;
    endless_ = recovery_ = true;
    return true;
  }
  /// Carries the invariant set E(s.q, Q) and its law s for after the end of a tube that does
  /// not end inside the set (recovering()): a state that is inside the set after the tube has
  /// run out is held there by the set's law, where the last sample's law promises nothing.
  void setRecovery(const Sample& s, const Mat<NX, NX>& Q) {
    if (!valid()) return;
    term_ = s;
    Qterm_ = Q;
    recovery_ = true;
  }
  /// Grid sample j (0..perInterval) of interval k.
  const Sample& sample(int k, int j) const { return s_[index(k, j)]; }
  Sample& sample(int k, int j) { return s_[index(k, j)]; }
  /// The tube's shape matrix at grid sample j of interval k (for monitoring and figures).
  const Mat<NX, NX>& shape(int k, int j) const { return Q_[index(k, j)]; }
  Mat<NX, NX>& shape(int k, int j) { return Q_[index(k, j)]; }

  /// The interpolated centre and shape at absolute time t (same interpolation as at()).
  void tubeAt(double t, Vec<NX>& q, Mat<NX, NX>& Q) const {
    if (!valid()) {
      q.setZero();
      Q.setZero();
      return;
    }
    if (inTerminal(t)) {
      q = term_.q;
      Q = Qterm_;
      return;
    }
    int k, j;
    double th;
    locate(t, k, j, th);
    q = s_[index(k, j)].q + th * (s_[index(k, j + 1)].q - s_[index(k, j)].q);
    Q = Q_[index(k, j)] + th * (Q_[index(k, j + 1)] - Q_[index(k, j)]);
  }

  /// The linearly interpolated sample at absolute time t (clamped to the covered range).
  void at(double t, Sample& out) const { interpolate(t, out, nullptr); }

  /// (x - q)^T Q^-1 (x - q) of the interpolated tube at absolute time t (<= 1: inside), with
  /// g = Q^-1 (x - q); +inf (and g = 0) when the interpolated Q is not positive definite.
  double ratio(double t, const Vec<NX>& x, Vec<NX>& g) const {
    Vec<NX> q;
    Mat<NX, NX> Q;
    tubeAt(t, q, Q);
    return ellipsoidRatio(q, Q, x, g);
  }

  /// The box every input of the feedback law lies in over [ta, tb]: per input, the extremes
  /// of u_x,i -+ sqrt(M_ii) over the grid samples bracketing the window (mu lies in E(u_x, M)
  /// of the interpolated sample; u_x is constant and M linear on each grid segment, so the
  /// segment's ends bound it).
  void inputEnvelope(double ta, double tb, Vec<NU>& lo, Vec<NU>& hi) const {
    lo.setConstant(INFINITY);
    hi.setConstant(-INFINITY);
    if (!valid()) return;
    auto add = [&](const Sample& s) {
      for (int r = 0; r < NU; ++r) {
        const double w = std::sqrt(std::max(s.M(r, r), 0.0));
        lo(r) = std::min(lo(r), s.ux(r) - w);
        hi(r) = std::max(hi(r), s.ux(r) + w);
      }
    };
    if (inTerminal(tb)) add(term_);
    if (inTerminal(ta)) return;
    int ka, ja, kb, jb;
    double th;
    locate(ta, ka, ja, th);
    locate(tb, kb, jb, th);
    for (std::size_t i = index(ka, ja); i <= index(kb, jb + 1); ++i) add(s_[i]);
  }

  /// mu of the tube at absolute time t and state x; after the end of a tube that carries the
  /// invariant set (recovering()), the set's law once x is inside the set.
  MuStatus feedback(double t, const Vec<NX>& x, Vec<NU>& u, Sample& scratch) const {
    if (gainFn_) return feedbackWithGain(t, x, u, scratch);
    if (recovering(t)) {
      Vec<NX> g;
      if (setRatio(x, g) <= 1.0) return mu(term_, x, u);
    }
    at(t, scratch);
    return mu(scratch, x, u);
  }

 private:
  // feedback() with G(x): g = Q^-1 (x - q) of the interpolated (or the set's) ellipsoid.
  MuStatus feedbackWithGain(double t, const Vec<NX>& x, Vec<NU>& u, Sample& scratch) const {
    Mat<NX, NU> Gx;
    gainFn_(gainModel_, x, Gx);
    Vec<NX> g;
    if (recovering(t) && setRatio(x, g) <= 1.0) return muWithGain<NX, NU>(term_, x, g, Gx, u);
    if (inTerminal(t)) return muWithGain<NX, NU>(term_, Qterm_, x, Gx, u);
    Mat<NX, NX> Q;
    interpolate(t, scratch, &Q);
    return muWithGain<NX, NU>(scratch, Q, x, Gx, u);
  }

  // at(), and with Q also the interpolated shape, from one locate().
  void interpolate(double t, Sample& out, Mat<NX, NX>* Q) const {
    if (!valid()) {
      out = Sample{};
      if (Q) Q->setZero();
      return;
    }
    if (inTerminal(t)) {
      out = term_;
      if (Q) *Q = Qterm_;
      return;
    }
    int k, j;
    double th;
    locate(t, k, j, th);
    const std::size_t i = index(k, j);
    const Sample& a = s_[i];
    const Sample& b = s_[i + 1];
    out.q = a.q + th * (b.q - a.q);
    out.ux = a.ux + th * (b.ux - a.ux);
    out.M = a.M + th * (b.M - a.M);
    out.GtQinv = a.GtQinv + th * (b.GtQinv - a.GtQinv);
    out.zeroTol = std::max(a.zeroTol, b.zeroTol);
    if (Q) *Q = Q_[i] + th * (Q_[i + 1] - Q_[i]);
  }

  // An empty buffer (never certified, valid() false) has no samples: callers get zeros, a
  // ratio of +inf and no input envelope, never an out-of-range index.
  // The input held from t until the next fast step is the law of the interval that hold runs
  // in: a t at an interval boundary to within round-off (the fine grid's n h against t0 + k dt
  // differs by ulps) takes the new interval, whose u_x (and, after the horizon, the tail's
  // input or the invariant set's law) the centre follows from there. Taking the old one held
  // its u_x for a whole fine period while the centre followed the new one, enough to leave a
  // thin tube (docs/realtime.md, "Holds across an interval boundary"). q and Q are continuous
  // there, so nothing else moves.
  void locate(double t, int& k, int& j, double& th) const {
    double r = std::max(0.0, (t - t0_) / dt_);
    if (const double up = std::ceil(r); up - r < kBoundaryTol) r = up;
    k = std::min(static_cast<int>(r), n_ - 1);
    const int m = perInterval(k);
    const double loc = std::clamp((r - k) * m, 0.0, static_cast<double>(m));
    j = std::min(static_cast<int>(loc), m - 1);
    th = loc - j;
  }
  // (x - q)^T Q^-1 (x - q) with g = Q^-1 (x - q); +inf (g = 0) when Q is not positive
  // definite. The feedback law's fixed-size factor: a simulated loop calls this at every fine
  // step, where Eigen's LLT made the step's checks cost three times as much
  // (docs/performance.md).
  static double ellipsoidRatio(const Vec<NX>& q, const Mat<NX, NX>& Q, const Vec<NX>& x,
                               Vec<NX>& g) {
    Mat<NX, NX> L;
    if (!feedback_detail::cholesky<NX>(Q, L)) {
      g.setZero();
      return INFINITY;
    }
    const Vec<NX> d = x - q;
    g = d;
    feedback_detail::choleskySolve<NX, 1>(L, g);
    return d.dot(g);
  }
  // A hold from t runs after the last interval (to within round-off, as in locate()).
  bool pastEnd(double t) const { return (t - t0_) / dt_ >= n_ - kBoundaryTol; }
  std::size_t index(int k, int j) const {
    const int base = k <= nh_ ? k * (m_ + 1) : (nh_ + 1) * (m_ + 1) + (k - nh_ - 1) * (mt_ + 1);
    return static_cast<std::size_t>(base + j);
  }
  static constexpr double kBoundaryTol = 1e-9;  ///< in intervals: round-off, not time
  int m_ = 1, mt_ = 1, cap_ = 0, capTail_ = 0, n_ = 0, nh_ = 0;
  bool endless_ = false, recovery_ = false;
  Sample term_;
  Mat<NX, NX> Qterm_ = Mat<NX, NX>::Zero();
  std::vector<Sample> s_;
  std::vector<Mat<NX, NX>> Q_;
  double t0_ = 0.0, dt_ = 1.0;
  std::uint64_t id_ = 0;
  const void* gainModel_ = nullptr;
  GainFn gainFn_ = nullptr;
};

/// PublishedTube::GainFn of model type M.
template <class M>
void modelInputGain(const void* m, const Vec<M::nx>& x, Mat<M::nx, M::nu>& G) {
  inputGain<M, double>(*static_cast<const M*>(m), x, G);
}

}  // namespace tubempc
