// Monte Carlo check of a tube's robust forward invariance (`tubempc tube-check`, docs/tube.md). The
// tube (q, Q) is integrated on the fine grid of the plant with its piecewise-constant controls; N
// true trajectories of x' = f(x, w) + G mu(t, x) start inside E(q0, Q0) and are driven by
// disturbances in W (uniform, boundary, adversarial). Both the plant and the tube use RK4 at the
// same fine step with mu and w held over a step (the low-level zero-order hold), so the ratio (x -
// q)^T Q^-1 (x - q) measures invariance and not integration error.
#pragma once
#include <algorithm>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "tubempc/control/boundary_feedback.hpp"
#include "tubempc/sim/disturbance.hpp"
#include "tubempc/sim/plant.hpp"
#include "tubempc/tube/heuristics.hpp"
#include "tubempc/tube/tube_trajectory.hpp"

namespace tubempc {

struct TubeCheckOptions {
  int runs = 200;                 ///< number of simulated trajectories
  std::uint64_t seed = 1;         ///< base seed; run i uses its own stream
  double fineStep = 20e-6;        ///< plant, tube and low-level period [s]
  double disturbanceHold = 0.01;  ///< piecewise-constant disturbance period [s]
  double inputTol = 1e-9;         ///< mu outside U by more than this counts as a violation
  double disturbanceScale = 1.0;  ///< simulate with E(q_w, s^2 Q_w): s > 1 leaves the design set
  int jobs = 1;                   ///< worker threads
};

struct TubeCheckResult {
  int runs = 0;
  double maxTubeRatio = 0;         ///< max over runs and fine steps
  double maxRatio[3] = {0, 0, 0};  ///< the same by DisturbanceKind
  double maxRatioAfterStart = 0;   ///< max over runs and fine steps k >= 1 (t > 0)
  long inputBoundViolations = 0;   ///< fine steps with mu outside U (+ inputTol)
  long fineGridViolations7 = 0;    ///< fine tube nodes violating (7)
  long fineGridIndefinite = 0;     ///< fine tube nodes with Q not positive definite
  int fineSteps = 0;
  std::vector<double> tubeRadiusEnd;  ///< sqrt(diag Q(T))
  bool ok = true;                     ///< the fine tube could be integrated
};

/// The fine-grid tube: one prepared feedback sample and Q^-1 per fine step.
template <int NX, int NU, int NW>
struct FineTube {
  std::vector<FeedbackSample<NX, NU>> mu;
  std::vector<Mat<NX, NX>> Qinv;
  std::vector<Mat<NW, NX>> adversary;  ///< L_w^T B^T Q^-1: worst w direction for x - q
  Mat<NX, NX> Qend;
};

template <class Dyn>
bool buildFineTube(const Dyn& dyn, const TubeTrajectory<Dyn>& tube, double hf, int perInterval,
                   FineTube<Dyn::nx, Dyn::nu, Dyn::nw>& ft, TubeCheckResult& res) {
  constexpr int nx = Dyn::nx, nu = Dyn::nu, nw = Dyn::nw, nz = Dyn::nz;
  const auto& sys = dyn.model().system();
  const Mat<nw, nw> Lw = ellipsoidFactor<nw>(sys.W.Q);
  const int n = tube.intervals() * perInterval;
  ft.mu.resize(n + 1);
  ft.Qinv.resize(n + 1);
  ft.adversary.resize(n + 1);
  Vec<nz> z = tube.z[0];
  for (int k = 0; k <= n; ++k) {
    const int iv = std::min(k / perInterval, tube.intervals() - 1);
    const auto& v = tube.v[iv];
    const Vec<nx> q = z.template head<nx>();
    Mat<nx, nx> Q;
    unpackSym<nx>(z.template tail<Dyn::nQ>(), Q);
    Mat<nu, nx> K;
    Dyn::Layout::unpackK(v, K);
    const Vec<nu> ux = v.template segment<nu>(Dyn::Layout::kUx);
    Mat<nx, nu> G;
    dyn.template gain<double>(q, G);
    if (!prepareFeedback<nx, nu>(q, Q, ux, K, G, ft.mu[k])) ++res.fineGridIndefinite;
    if (tightenedBoundViolation<nx, nu>(sys.U, ux, K, Q) > 0.0) ++res.fineGridViolations7;
    Eigen::LLT<Mat<nx, nx>> llt(Q);
    ft.Qinv[k] = llt.solve(Mat<nx, nx>::Identity());
    Mat<nx, nx> A;
    Mat<nx, nw> B;
    linearize(dyn.model(), q, sys.W.q, A, B);
    ft.adversary[k] = Lw.transpose() * B.transpose() * ft.Qinv[k];
    ft.Qend = Q;
    if (k == n) break;
    const auto F = [&](const Vec<nz>& zz, Vec<nz>& zd) {
      return dyn.template rhs<double>(zz, v, zd);
    };
    if (!rk4Step<nz>(F, z, hf, z)) return false;
  }
  return true;
}

/// Runs the check for a given tube. Initial states alternate between uniform inside and
/// on the boundary of E(q0, Q0); run i uses DisturbanceKind(i % 3).
template <class Dyn>
TubeCheckResult runTubeCheck(const Dyn& dyn, const TubeTrajectory<Dyn>& tube,
                             const TubeCheckOptions& opt) {
  constexpr int nx = Dyn::nx, nu = Dyn::nu, nw = Dyn::nw;
  const auto& sys = dyn.model().system();
  TubeCheckResult res;
  res.runs = opt.runs;
  const int perInterval = static_cast<int>(std::lround(tube.dt / opt.fineStep));
  const double hf = tube.dt / perInterval;
  FineTube<nx, nu, nw> ft;
  if (!buildFineTube(dyn, tube, hf, perInterval, ft, res)) {
    res.ok = false;
    return res;
  }
  const int n = static_cast<int>(ft.mu.size()) - 1;
  res.fineSteps = n;
  for (int i = 0; i < nx; ++i) res.tubeRadiusEnd.push_back(std::sqrt(ft.Qend(i, i)));

  struct RunStats {
    double maxRatio = 0;
    double maxRatioAfterStart = 0;
    long inputViolations = 0;
  };
  std::vector<RunStats> stats(opt.runs);
  const Mat<nx, nx> L0 = ellipsoidFactor<nx>(tube.Q(0));
  const Vec<nx> q0 = tube.q(0);
  Ellipsoid<nw> Wsim = sys.W;
  Wsim.Q *= opt.disturbanceScale * opt.disturbanceScale;
  const Mat<nw, nw> Lw = ellipsoidFactor<nw>(Wsim.Q);

  auto simulate = [&](int r) {
    std::mt19937_64 rng(opt.seed * 0x9E3779B97F4A7C15ULL + static_cast<std::uint64_t>(r));
    const auto kind = static_cast<DisturbanceKind>(r % 3);
    PiecewiseDisturbance<nw> dist(Wsim, kind, opt.disturbanceHold, rng());
    Vec<nx> x = (r / 3) % 2 == 0 ? sampleInside<nx>(q0, L0, rng) : sampleBoundary<nx>(q0, L0, rng);
    RunStats s;
    Vec<nu> u;
    Vec<nw> w;
    for (int k = 0; k <= n; ++k) {
      const auto& fs = ft.mu[k];
      const Vec<nx> e = x - fs.q;
      const double ratio = e.dot(ft.Qinv[k] * e);
      s.maxRatio = std::max(s.maxRatio, ratio);
      if (k > 0) s.maxRatioAfterStart = std::max(s.maxRatioAfterStart, ratio);
      if (k == n) break;
      if constexpr (Dyn::kStateGain) {
        Mat<nx, nu> Gx;  // the law with G(x) (method section 11)
        dyn.template gain<double>(x, Gx);
        muWithGain<nx, nu>(fs, x, Vec<nx>(ft.Qinv[k] * e), Gx, u);
      } else {
        mu<nx, nu>(fs, x, u);
      }
      for (int i = 0; i < nu; ++i)
        if (u(i) > sys.U.hi(i) + opt.inputTol || u(i) < sys.U.lo(i) - opt.inputTol)
          ++s.inputViolations;
      if (kind == DisturbanceKind::Adversarial) {
        const Vec<nw> d = ft.adversary[k] * e;
        const double dn = d.norm();
        w = sys.W.q + (dn > 0.0 ? (Lw * d / dn).eval() : Vec<nw>::Zero().eval());
      } else {
        w = dist.at(k * hf);
      }
      plantStep(dyn.model(), x, u, w, hf);
    }
    stats[r] = s;
  };

  const int jobs = std::max(1, std::min(opt.jobs, opt.runs));
  std::vector<std::thread> pool;
  for (int j = 0; j < jobs; ++j)
    pool.emplace_back([&, j] {
      for (int r = j; r < opt.runs; r += jobs) simulate(r);
    });
  for (auto& t : pool) t.join();

  for (int r = 0; r < opt.runs; ++r) {
    res.maxTubeRatio = std::max(res.maxTubeRatio, stats[r].maxRatio);
    res.maxRatio[r % 3] = std::max(res.maxRatio[r % 3], stats[r].maxRatio);
    res.maxRatioAfterStart = std::max(res.maxRatioAfterStart, stats[r].maxRatioAfterStart);
    res.inputBoundViolations += stats[r].inputViolations;
  }
  return res;
}

}  // namespace tubempc
