// Options, statuses and per-call information of the real-time iteration solver.
#pragma once
#include <cstdint>

#include "tubempc/qp/dense_qp.hpp"

namespace tubempc {

/// The QP Hessian. Gauss-Newton (plus the exact Hessians of the smooth terms) is the RTI
/// default. Bfgs starts from it and refines it with damped BFGS updates of the Lagrangian
/// (Powell): it restores the curvature that Gauss-Newton drops (e.g. of trace(P Q(u)),
/// a linear cost of a state that depends nonlinearly on the controls); use it for SQP at a
/// fixed measurement (validation, initialisation).
enum class HessianKind : std::uint8_t { GaussNewton, Bfgs };

struct RtiOptions {
  HessianKind hessian = HessianKind::GaussNewton;  ///< see HessianKind
  double levenbergMarquardt = 1e-6;                ///< mu I added to the condensed Hessian
  bool rolloutNodes = false;     ///< after a step, re-integrate the nodes from x_0 (tube MPC,
                                 ///< method 8.1) instead of the linearised multiple-shooting update
  int maxStepHalvings = 8;       ///< rollout mode: halve a step whose rollout leaves the domain
  bool meritLineSearch = false;  ///< rollout mode: also halve until the l1 merit
                                 ///< cost + sigma * violation does not increase
  double meritSigma = 0.0;       ///< sigma >= this and >= 2 max |QP multiplier|
  /// Adaptive box trust region: |du_i| <= radius * (uhi_i - ulo_i) (finite spans only);
  /// the radius halves when a step had to be shortened and doubles after a full step.
  /// 0 switches it off.
  double trustRadius = 0.0;
  double trustRadiusMin = 1e-4;  ///< the radius never shrinks below this
  double sqpTol = 1e-9;          ///< sqp(): stop when |dU|_inf and the gaps fall below this
  /// When the QP is infeasible, solve it once more with every general constraint relaxed to
  /// what the zero step already achieves (lbA <- min(lbA, 0), ubA <- max(ubA, 0)): always
  /// feasible (u inside its box), its step never increases a linearised violation and
  /// satisfied rows stay satisfied. The RTI then succeeds with RtiInfo::relaxed set, instead
  /// of failing with QpFailed. A certainty-equivalent controller past its constraint, or a
  /// tube whose linearisation lost feasibility, keeps getting a descent step.
  bool relaxInfeasible = false;
  QpOptions qp;  ///< options of the dense QP solver
};

enum class RtiStatus : std::uint8_t {
  Ok,
  IntegrationFailed,  ///< the dynamics were undefined along the prediction (kept previous)
  EvaluationFailed,   ///< a cost or constraint was undefined (kept previous)
  QpFailed,           ///< the QP was infeasible or failed (kept previous)
  StepRejected,       ///< rollout mode: no step length kept the rollout in the domain
  NotPrepared,        ///< feedback() without a successful prepare()
  InvalidMeasurement  ///< the measurement is not finite (kept previous)
};

inline const char* to_string(RtiStatus s) {
  switch (s) {
    case RtiStatus::Ok:
      return "ok";
    case RtiStatus::IntegrationFailed:
      return "integration failed";
    case RtiStatus::EvaluationFailed:
      return "evaluation failed";
    case RtiStatus::QpFailed:
      return "QP failed";
    case RtiStatus::StepRejected:
      return "step rejected";
    case RtiStatus::NotPrepared:
      return "not prepared";
    case RtiStatus::InvalidMeasurement:
      return "invalid measurement";
  }
  return "?";
}

/// Per-call figures (microseconds) of the last prepare() + feedback().
struct RtiInfo {
  RtiStatus status = RtiStatus::NotPrepared;
  QpStatus qpStatus = QpStatus::InvalidInput;
  int qpIterations = 0;
  double stepLength = 0;  ///< fraction of the QP step taken (rollout mode may halve it)
  double stepNorm = 0;    ///< |alpha dU|_inf
  double tIntegrate = 0;  ///< integration and sensitivities
  double tCondense = 0;   ///< node evaluations and condensing
  double tPrepare = 0;    ///< the whole preparation phase
  double tQp = 0;         ///< the QP solve
  double tFeedback = 0;   ///< the whole feedback phase (embedding, QP, step)
  double cost = 0;        ///< objective at the linearisation point
  double violation = 0;   ///< sum of constraint violations at the linearisation point
  bool relaxed = false;   ///< the QP was infeasible and its relaxation was solved
};

}  // namespace tubempc
