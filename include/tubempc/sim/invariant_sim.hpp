// Simulation evidence for an invariant set (docs/invariant.md): the plant under the boundary
// feedback law mu of the constant tube (x_ref, Q_ref, u_ref, K_ref), started on the boundary of
// E(x_ref, Q_ref), under the disturbance in W that pushes it outward fastest (adversarial) or a
// random boundary point of W. It reports the largest (x - x_ref)^T Q_ref^-1 (x - x_ref) seen:
// <= 1 (up to the integrator's error) where the set is invariant. Set-up code: allocates.
#pragma once
#include <cstdint>
#include <random>

#include "tubempc/control/boundary_feedback.hpp"
#include "tubempc/core/ellipsoid.hpp"
#include "tubempc/sim/plant.hpp"
#include "tubempc/tube/invariant_set.hpp"

namespace tubempc {

struct InvariantSimOptions {
  int starts = 40;          ///< boundary starting points
  double duration = 1.5;    ///< [s] per start
  double step = 1e-4;       ///< plant and feedback period [s]
  bool adversarial = true;  ///< false: a random boundary point of W, held for `hold`
  double hold = 0.01;       ///< [s]
  double scale = 1.0;       ///< w = q_w + scale (w' - q_w): > 1 leaves W (the set may break)
  std::uint64_t seed = 1;
};

struct InvariantSimResult {
  double maxRatio = 0;      ///< largest (x - x_ref)^T Q^-1 (x - x_ref) over all steps
  int inputViolations = 0;  ///< steps whose input left U (by more than 1e-9)
  bool finite = true;
};

template <InputAffineModel M>
InvariantSimResult simulateInvariantSet(const M& m, const InvariantSet<M::nx, M::nu>& set,
                                        const InvariantSimOptions& o = {}) {
  constexpr int nx = M::nx, nu = M::nu, nw = M::nw;
  const auto& sys = m.system();
  InvariantSimResult r;
  FeedbackSample<nx, nu> fs;
  Mat<nx, nu> G;
  inputGain<M, double>(m, set.xref, G);
  if (!prepareFeedback<nx, nu>(set.xref, set.Q, set.uref, set.K, G, fs)) {
    r.finite = false;
    return r;
  }
  const Eigen::LLT<Mat<nx, nx>> llt(set.Q);
  const Mat<nx, nx> L = ellipsoidFactor<nx>(set.Q);
  const Mat<nw, nw> Lw = ellipsoidFactor<nw>(sys.W.Q);
  std::mt19937_64 rng(o.seed);
  const int steps = static_cast<int>(std::ceil(o.duration / o.step));
  const int holdSteps = std::max(1, static_cast<int>(std::lround(o.hold / o.step)));
  for (int s = 0; s < o.starts; ++s) {
    Vec<nx> x = sampleBoundary<nx>(set.xref, L, rng);
    Vec<nw> w = sys.W.q;
    for (int k = 0; k < steps; ++k) {
      const Vec<nx> e = x - set.xref;
      const Vec<nx> g = llt.solve(e);
      const double ratio = e.dot(g);
      if (!std::isfinite(ratio)) {
        r.finite = false;
        return r;
      }
      r.maxRatio = std::max(r.maxRatio, ratio);
      if (o.adversarial) {
        Mat<nx, nx> A;
        Mat<nx, nw> B;
        linearize(m, x, sys.W.q, A, B);
        const Vec<nw> dir = sys.W.Q * (B.transpose() * g);
        const double n = std::sqrt(std::max(dir.dot(B.transpose() * g), 0.0));
        w = n > 0 ? Vec<nw>(sys.W.q + o.scale * dir / n) : sys.W.q;
      } else if (k % holdSteps == 0) {
        w = sys.W.q + o.scale * Lw * sampleUnitSphere<nw>(rng);
      }
      Vec<nu> u;
      if constexpr (StateInputGain<M>) {
        inputGain<M, double>(m, x, G);  // the law with G(x) (method section 11)
        muWithGain<nx, nu>(fs, x, g, G, u);
      } else {
        mu(fs, x, u);
      }
      if (((u - sys.U.hi).array() > 1e-9).any() || ((sys.U.lo - u).array() > 1e-9).any())
        ++r.inputViolations;
      plantStep(m, x, u, w, o.step);
    }
  }
  return r;
}

}  // namespace tubempc
