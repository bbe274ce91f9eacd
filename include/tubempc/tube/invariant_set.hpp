// The robust invariant terminal set of method section 3 (docs/invariant.md): an ellipsoid
// E(x_ref, Q_ref) with gains (u_ref, lambda, kappa, K_ref) such that
//   Phi(x_ref, Q_ref, lambda, kappa, K_ref) <= 0      (the tube ODE cannot grow it)
//   u_ref,i +- sqrt(K_i Q_ref K_i^T) inside [lo_i, hi_i]   (the tightened input bounds (7))
//   C_j^T x_ref + sqrt(C_j^T Q_ref C_j) <= c_j           (the state constraints (10))
// with small trace. u_ref is fixed by the equilibrium f(x_ref, q_w) + G u_ref = 0. For fixed
// (lambda, kappa) and Omega bounded by its value Omega_bar(D) at radius D on the components it
// depends on, this is the LMI of invariant_lmi.hpp; the search over (lambda, kappa, D) is
// outside it. The answer is accepted only when checkInvariantSet, in double precision with the
// model's own bounder at Q_ref (not Omega_bar), confirms it. Set-up code: allocates.
#pragma once
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "tubempc/model/derivatives.hpp"
#include "tubempc/tube/bounder.hpp"
#include "tubempc/tube/invariant_lmi.hpp"

namespace tubempc {

/// Which invariant set: the smallest trace (the spec's objective), or the largest scaled copy
/// `Q >= t Q_small` of the smallest one, which tubes with bounded gains can reach
/// (docs/invariant.md, "The reachable set").
enum class InvariantObjective { Smallest, Largest };

struct InvariantSetOptions {
  InvariantObjective objective = InvariantObjective::Smallest;
  double lambdaMin = 0.1, lambdaMax = 100.0;  ///< the tube OCP's ranges (tube.lambda_*)
  double kappaMin = 0.1, kappaMax = 1000.0;   ///< (tube.kappa_*)
  int grid = 7;  ///< log-spaced values of lambda and of kappa (grid x grid LMIs)
  std::vector<double> radii = {0.02, 0.05, 0.1, 0.2};  ///< candidate D (state units)
  /// Per-state factors: Q(k, k) <= (D scale_k)^2 (empty: 1 for every state). For states of
  /// different units or distances to the bounder's domain (a tank level near empty).
  VecX radiusScale;
  double inputBackoff = 0.02;  ///< keep this fraction of each half-range of U free (as (7))
  double margin = 1e-6;        ///< the LMI asks Phi <= -margin I
  int refine = 8;              ///< pattern-search halvings around the best grid point
  /// With a G(x) (method section 11): the fractions rho of each input's margin the set's law
  /// may use, searched in turn. The LMI's input rows then keep sqrt(K_i Q K_i^T) <= rho r_i,
  /// and the bounder's input box has those radii: a smaller rho, a smaller Omega.
  std::vector<double> inputFractions = {1.0, 0.5, 0.25, 0.1, 0.05, 0.02};
};

enum class InvariantStatus {
  Ok,
  NotEquilibrium,
  NoInputMargin,
  OutsideConstraints,
  NotFound,
  Unavailable
};

inline const char* to_string(InvariantStatus s) {
  switch (s) {
    case InvariantStatus::Ok:
      return "ok";
    case InvariantStatus::NotEquilibrium:
      return "x_ref is not an equilibrium: no input u_ref with f(x_ref, q_w) + G u_ref = 0";
    case InvariantStatus::NoInputMargin:
      return "u_ref touches an input bound";
    case InvariantStatus::OutsideConstraints:
      return "x_ref is on or outside a state constraint";
    case InvariantStatus::NotFound:
      return "no (lambda, kappa, D) of the search gives a verified invariant set";
    case InvariantStatus::Unavailable:
      return "built without an SDP solver (libdsdp-dev)";
  }
  return "?";
}

/// What checkInvariantSet measured, in double precision.
struct InvariantCheck {
  double maxEigPhi = INFINITY;        ///< largest eigenvalue of Phi (<= 0: invariant)
  double inputMarginMin = -INFINITY;  ///< min_i of the distance of E(u_ref, K Q K^T) to U's faces
  double stateMarginMin = INFINITY;   ///< min_j c_j - C_j^T x_ref - sqrt(C_j^T Q C_j) (inf: none)
  bool bounderValid = false;
  bool ok() const {
    return bounderValid && maxEigPhi <= 0 && inputMarginMin >= 0 && stateMarginMin >= 0;
  }
};

/// Why the search's candidates failed, one count per reason (the first that applies): what a
/// failed search says to change (docs/invariant.md, "When no set is found").
struct InvariantMisses {
  int radiiOutsideDomain = 0;  ///< radii D at which the bounder is outside its domain
  int infeasible = 0;          ///< LMIs without a (positive definite) solution
  int bounder = 0;             ///< the model's bounder invalid at the candidate
  int phi = 0;                 ///< Phi <= 0 failed in double precision
  int inputMargin = 0;         ///< the tightened input bounds (7) failed
  int stateMargin = 0;         ///< a state constraint (10) failed
  /// "180 infeasible, 36 failed Phi <= 0": the nonzero counts (of the LMIs solved).
  std::string text() const;
};

/// Each reason of InvariantMisses: its count, its name in JSON and its wording in text().
struct InvariantMissReason {
  int InvariantMisses::*count;
  const char* json;
  const char* text;
};
inline constexpr std::array<InvariantMissReason, 6> kInvariantMissReasons{{
    {&InvariantMisses::radiiOutsideDomain, "radii_outside_domain",
     "radii outside the bounder's domain"},
    {&InvariantMisses::infeasible, "infeasible", "infeasible"},
    {&InvariantMisses::bounder, "bounder_invalid", "bounder invalid"},
    {&InvariantMisses::phi, "phi", "failed Phi <= 0"},
    {&InvariantMisses::inputMargin, "input_margin", "failed the input margin"},
    {&InvariantMisses::stateMargin, "state_margin", "failed the state margin"},
}};

inline std::string InvariantMisses::text() const {
  std::string s;
  for (const InvariantMissReason& r : kInvariantMissReasons)
    if (const int n = this->*r.count; n > 0)
      s += (s.empty() ? "" : ", ") + std::to_string(n) + " " + r.text;
  return s;
}

template <int NX, int NU>
struct InvariantSet {
  InvariantStatus status = InvariantStatus::NotFound;
  Vec<NX> xref = Vec<NX>::Zero();
  Vec<NU> uref = Vec<NU>::Zero();
  Mat<NX, NX> Q = Mat<NX, NX>::Zero();
  Mat<NU, NX> K = Mat<NU, NX>::Zero();
  double lambda = 0, kappa = 0, radius = 0, trace = INFINITY;
  double smallestTrace = INFINITY;  ///< trace of the smallest set (the Largest search's shape)
  double scale = 1;                 ///< Largest: Q >= scale Q_small (1 for Smallest)
  InvariantCheck check;
  int lmis = 0;      ///< LMIs solved
  int verified = 0;  ///< of which passed checkInvariantSet
  InvariantMisses misses;
  bool stored = false;  ///< taken from the model's stored set (scenario/stored_invariant_set.hpp)
};

/// u_ref holds x_ref at rest: f(x_ref, q_w) + G(x_ref) u_ref = 0 to 1e-9 (1 + |f|).
template <InputAffineModel M>
bool holdsAtRest(const M& m, const Vec<M::nx>& xref, const Vec<M::nu>& uref) {
  Vec<M::nx> fx, xd;
  m.template f<double>(xref, m.system().W.q, fx);
  fieldRhs<M, double>(m, xref, uref, m.system().W.q, xd);
  return xd.norm() <= 1e-9 * (1 + fx.norm());
}

/// Phi, the input margins and the state margins of the candidate, with the model's bounder.
template <InputAffineModel M, TubeBounder<M> B>
InvariantCheck checkInvariantSet(const M& m, const B& bounder, const Vec<M::nx>& xref,
                                 const Vec<M::nu>& uref, const Mat<M::nx, M::nx>& Q,
                                 const Mat<M::nu, M::nx>& K, double lambda, double kappa) {
  constexpr int nx = M::nx, nu = M::nu, nw = M::nw;
  const auto& sys = m.system();
  InvariantCheck c;
  Mat<nx, nx> A, Om;
  Mat<nx, nw> Bw;
  Mat<nx, nu> G;
  linearizeField(m, xref, uref, sys.W.q, A, Bw, G);
  if constexpr (StateInputGain<M>)
    c.bounderValid = bounder.template omega<double>(xref, Q, uref, K, Om);
  else
    c.bounderValid = bounder.template omega<double>(xref, Q, Om);
  c.bounderValid = c.bounderValid && Om.allFinite();
  if (!c.bounderValid) return c;
  const Mat<nx, nx> Acl = A - G * K;
  Mat<nx, nx> Phi = Acl * Q + Q * Acl.transpose() + (1 / lambda + 1 / kappa) * Q +
                    lambda * Bw * sys.W.Q * Bw.transpose() + kappa * Om;
  Phi = (0.5 * (Phi + Phi.transpose())).eval();
  c.maxEigPhi = Eigen::SelfAdjointEigenSolver<Mat<nx, nx>>(Phi, Eigen::EigenvaluesOnly)
                    .eigenvalues()
                    .maxCoeff();
  for (int i = 0; i < nu; ++i) {
    const double rad = std::sqrt(std::max(K.row(i).dot(Q * K.row(i).transpose()), 0.0));
    c.inputMarginMin = i == 0 ? INFINITY : c.inputMarginMin;
    c.inputMarginMin =
        std::min({c.inputMarginMin, sys.U.hi(i) - uref(i) - rad, uref(i) - rad - sys.U.lo(i)});
  }
  for (int j = 0; j < sys.X.count(); ++j) {
    const auto Cj = sys.X.C.col(j);
    c.stateMarginMin = std::min(
        c.stateMarginMin, sys.X.c(j) - Cj.dot(xref) - std::sqrt(std::max(Cj.dot(Q * Cj), 0.0)));
  }
  return c;
}

/// Searches (lambda, kappa) on a log grid for each radius D, solving the LMI at each point,
/// then refines around the best verified point by a pattern search in log space.
template <InputAffineModel M, TubeBounder<M> B>
InvariantSet<M::nx, M::nu> computeInvariantSet(const M& m, const B& bounder, const Vec<M::nx>& xref,
                                               const InvariantSetOptions& opt = {}) {
  constexpr int nx = M::nx, nu = M::nu, nw = M::nw;
  const auto& sys = m.system();
  InvariantSet<nx, nu> out;
  out.xref = xref;
  if (!haveSdpSolver()) {
    out.status = InvariantStatus::Unavailable;
    return out;
  }
  // The equilibrium input: G(x_ref) u_ref = -f(x_ref, q_w), exactly.
  Vec<nx> fx;
  m.template f<double>(xref, sys.W.q, fx);
  Mat<nx, nu> G;
  inputGain<M, double>(m, xref, G);
  out.uref = G.colPivHouseholderQr().solve(-fx);
  if (!holdsAtRest(m, xref, out.uref)) {
    out.status = InvariantStatus::NotEquilibrium;
    return out;
  }
  InvariantLmi p;
  p.r = VecX(nu);
  for (int i = 0; i < nu; ++i) {
    const double half = 0.5 * (sys.U.hi(i) - sys.U.lo(i));
    p.r(i) = std::min(sys.U.hi(i) - out.uref(i), out.uref(i) - sys.U.lo(i)) -
             opt.inputBackoff * (std::isfinite(half) ? half : 0.0);
  }
  if (!(p.r.minCoeff() > 0)) {
    out.status = InvariantStatus::NoInputMargin;
    return out;
  }
  Mat<nx, nx> A;
  Mat<nx, nw> Bw;
  linearizeField(m, xref, out.uref, sys.W.q, A, Bw, G);
  p.A = A;
  p.G = G;
  p.margin = opt.margin;
  p.C = sys.X.C;
  p.d = VecX(sys.X.count());
  for (int j = 0; j < sys.X.count(); ++j) p.d(j) = sys.X.c(j) - sys.X.C.col(j).dot(xref);
  if (sys.X.count() > 0 && !(p.d.minCoeff() > 0)) {
    out.status = InvariantStatus::OutsideConstraints;
    return out;
  }
  const Mat<nx, nx> BQB = Bw * sys.W.Q * Bw.transpose();

  // Omega_bar at a shape: with a G(x) its input radii are those (7) allows (p.r), which bound
  // sqrt(K_i Q K_i^T) for every gain the LMI can return (method section 11).
  const auto omegaBar = [&](const Mat<nx, nx>& Qb, Mat<nx, nx>& Om) {
    if constexpr (StateInputGain<M>)
      return bounder.omegaBox(xref, Qb, out.uref, Vec<nu>(p.r), Om);
    else
      return bounder.template omega<double>(xref, Qb, Om);
  };
  // The components Omega depends on: those whose variance changes it at x_ref.
  const double tiny = 1e-12;
  Mat<nx, nx> Om0, Om1;
  std::vector<int> J;
  if (!omegaBar((tiny * Mat<nx, nx>::Identity()).eval(), Om0)) return out;
  for (int k = 0; k < nx; ++k) {
    Mat<nx, nx> Qk = tiny * Mat<nx, nx>::Identity();
    Qk(k, k) += 1e-4;
    if (!omegaBar(Qk, Om1) || (Om1 - Om0).norm() > 0) J.push_back(k);
  }
  p.diagIndex = J;

  auto logAt = [](double lo, double hi, double f) { return lo * std::pow(hi / lo, f); };
  struct Point {
    double lambda, kappa;
  };
  // Solves and verifies one (lambda, kappa) at the current Omega_bar; keeps the best. The
  // score is minimised: trace(Q), or -t with a shape p.S.
  double bestScore = INFINITY;
  Mat<nx, nx> shapeLinv = Mat<nx, nx>::Identity();  // L^-1 of the shape p.S = L L^T, when set
  auto tryPoint = [&](const Point& pt, double D) -> double {
    p.s = 1 / pt.lambda + 1 / pt.kappa;
    p.M0 = pt.lambda * BQB;
    p.M0 += pt.kappa * Om1;
    const LmiSolution sol = solveInvariantLmi(p);
    ++out.lmis;
    InvariantMisses& miss = out.misses;
    if (sol.status != LmiStatus::Ok) return ++miss.infeasible, INFINITY;
    const Mat<nx, nx> Q = 0.5 * (sol.Q + sol.Q.transpose());
    Eigen::LLT<Mat<nx, nx>> llt(Q);
    if (llt.info() != Eigen::Success) return ++miss.infeasible, INFINITY;
    const Mat<nu, nx> K = llt.solve(Mat<nx, nu>(sol.Y.transpose())).transpose();
    const InvariantCheck c =
        checkInvariantSet(m, bounder, xref, out.uref, Q, K, pt.lambda, pt.kappa);
    if (!c.ok()) {
      ++(!c.bounderValid        ? miss.bounder
         : c.maxEigPhi > 0      ? miss.phi
         : c.inputMarginMin < 0 ? miss.inputMargin
                                : miss.stateMargin);
      return INFINITY;
    }
    ++out.verified;
    const double tr = Q.trace();
    // With a shape the score is the verified scale: the largest t with Q >= t S in double
    // precision (the solver's t is not trusted either).
    double score = tr;
    if (p.S.size()) {
      score = -Eigen::SelfAdjointEigenSolver<Mat<nx, nx>>(shapeLinv * Q * shapeLinv.transpose(),
                                                          Eigen::EigenvaluesOnly)
                   .eigenvalues()
                   .minCoeff();
    }
    if (score < bestScore) {
      bestScore = score;
      out.status = InvariantStatus::Ok;
      out.Q = Q;
      out.K = K;
      out.lambda = pt.lambda;
      out.kappa = pt.kappa;
      out.radius = D;
      out.trace = tr;
      out.check = c;
    }
    return score;
  };
  const int g = std::max(opt.grid, 2);
  const std::vector<double> radii = J.empty() ? std::vector<double>{0.0} : opt.radii;
  // Sets Omega_bar = Omega(x_ref, D^2 on J) and the diagonal bounds; false outside the
  // bounder's domain.
  auto atRadius = [&](double D) {
    Mat<nx, nx> QD = tiny * Mat<nx, nx>::Identity();
    p.diagBound = VecX(static_cast<Eigen::Index>(J.size()));
    for (std::size_t i = 0; i < J.size(); ++i) {
      const int k = J[i];
      const double Dk = D * (opt.radiusScale.size() == nx ? opt.radiusScale(k) : 1.0);
      QD(k, k) = Dk * Dk;
      p.diagBound(static_cast<Eigen::Index>(i)) = Dk * Dk;
    }
    return omegaBar(QD, Om1) && Om1.allFinite();
  };
  // The grid over every radius, then the pattern search at the best radius.
  auto search = [&]() {
    double best = INFINITY, bestD = 0;
    Point bestPt{0, 0};
    for (double D : radii) {
      if (!atRadius(D)) {
        ++out.misses.radiiOutsideDomain;
        continue;
      }
      for (int a = 0; a < g; ++a)
        for (int b = 0; b < g; ++b) {
          const Point pt{logAt(opt.lambdaMin, opt.lambdaMax, a / double(g - 1)),
                         logAt(opt.kappaMin, opt.kappaMax, b / double(g - 1))};
          const double tr = tryPoint(pt, D);
          if (tr < best) best = tr, bestPt = pt, bestD = D;
        }
    }
    if (!std::isfinite(best) || !atRadius(bestD)) return;
    // Pattern search in (log lambda, log kappa) around the best grid point, inside the ranges.
    double step = std::log(opt.lambdaMax / opt.lambdaMin) / (g - 1) / 2;
    for (int it = 0; it < opt.refine; ++it, step /= 2) {
      bool moved = true;
      for (int moves = 0; moved && moves < 20; ++moves) {
        moved = false;
        for (const auto& [dl, dk] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
          const Point pt{
              std::clamp(bestPt.lambda * std::exp(dl * step), opt.lambdaMin, opt.lambdaMax),
              std::clamp(bestPt.kappa * std::exp(dk * step), opt.kappaMin, opt.kappaMax)};
          const double tr = tryPoint(pt, bestD);
          if (tr < best - 1e-12 * std::abs(best)) {
            best = tr, bestPt = pt, moved = true;
            break;
          }
        }
      }
    }
  };
  // A G(x): every input fraction rho in turn (the LMI's rows and Omega_bar's input box).
  const VecX r0 = p.r;
  const std::vector<double> fractions =
      StateInputGain<M> ? opt.inputFractions : std::vector<double>{1.0};
  const auto searchFractions = [&]() {
    for (const double rho : fractions) {
      p.r = rho * r0;
      search();
    }
  };
  searchFractions();
  out.smallestTrace = out.trace;
  if (opt.objective == InvariantObjective::Largest && out.status == InvariantStatus::Ok) {
    // The shape is the smallest set, normalised to trace 1 for the solver's scale; the result
    // keeps the smallest set unless a larger one verifies.
    p.S = out.Q / out.trace;
    const Mat<nx, nx> S = p.S;
    shapeLinv = Eigen::LLT<Mat<nx, nx>>(S).matrixL().solve(Mat<nx, nx>::Identity());
    bestScore = -out.trace;  // the smallest set itself: Q_small = trace(Q_small) S
    searchFractions();
    out.scale = -bestScore / out.smallestTrace;
  }
  return out;
}

}  // namespace tubempc
