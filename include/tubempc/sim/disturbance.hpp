// Disturbance realisations inside W = E(q_w, Q_w) for Monte Carlo simulation.
#pragma once
#include <random>

#include "tubempc/core/ellipsoid.hpp"

namespace tubempc {

enum class DisturbanceKind {
  Uniform,     ///< uniform in W, piecewise constant
  Boundary,    ///< uniform on the boundary of W, piecewise constant
  Adversarial  ///< on the boundary, pushing x away from the tube centre at every step
};

inline const char* to_string(DisturbanceKind k) {
  switch (k) {
    case DisturbanceKind::Uniform:
      return "uniform";
    case DisturbanceKind::Boundary:
      return "boundary";
    case DisturbanceKind::Adversarial:
      return "adversarial";
  }
  return "?";
}

/// Piecewise-constant random disturbance in W, redrawn every `hold` seconds.
template <int NW>
class PiecewiseDisturbance {
 public:
  PiecewiseDisturbance(const Ellipsoid<NW>& W, DisturbanceKind kind, double hold,
                       std::uint64_t seed)
      : q_(W.q), L_(ellipsoidFactor<NW>(W.Q)), kind_(kind), hold_(hold), rng_(seed) {}

  /// The disturbance at time t (times must not decrease).
  const Vec<NW>& at(double t) {
    if (t >= next_) {
      w_ = kind_ == DisturbanceKind::Uniform ? sampleInside<NW>(q_, L_, rng_)
                                             : sampleBoundary<NW>(q_, L_, rng_);
      while (next_ <= t) next_ += hold_;
    }
    return w_;
  }
  const Mat<NW, NW>& factor() const { return L_; }

 private:
  Vec<NW> q_;
  Mat<NW, NW> L_;
  DisturbanceKind kind_;
  double hold_;
  std::mt19937_64 rng_;
  double next_ = 0.0;
  Vec<NW> w_ = Vec<NW>::Zero();
};

}  // namespace tubempc
