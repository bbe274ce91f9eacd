// Deterministic closed-loop simulation on a simulated clock: the plant is integrated
// by RK4 at the fine period with the input and the disturbance held over each fine step.
//   tube MPC: every MPC period the high level runs TubeController::update from the measured
//     state; the certified tube starts `delay` later from an initial set that holds the state
//     there by construction (docs/handover.md) and is handed over then, after a guard check
//     that the state is inside it (a reject is counted). The low level evaluates mu of the
//     active tube at every fine step. Any unpublished sample keeps the last tube, whose
//     backup tail goes on after its horizon.
//   certainty-equivalent MPC: the first control, applied `delay` after the measurement, held.
// The same seed gives both controllers the same disturbance realisation w(t).
#pragma once
#include <cmath>
#include <vector>

#include "tubempc/control/ce_controller.hpp"
#include "tubempc/control/tube_controller.hpp"
#include "tubempc/core/timer.hpp"
#include "tubempc/scenario/scenario.hpp"
#include "tubempc/sim/disturbance.hpp"
#include "tubempc/sim/plant.hpp"

namespace tubempc {

struct LoopTiming {
  double period = 0.2;  ///< MPC period [s]
  double delay = 0.0;   ///< computation delay [s]
};

struct ClosedLoopOptions {
  double duration = 6.0;
  double finePeriod = 20e-6;
  SimDisturbance disturbance = SimDisturbance::Uniform;
  double hold = 0.01;
  double scale = 1.0;
  double exitTol = 1e-3;
  std::uint64_t seed = 1;
  double recordEvery = 0.0;      ///< > 0: record a trajectory row this often
  bool recordTubes = false;      ///< record every published tube's horizon (every recordEvery)
  double freezeFrom = INFINITY;  ///< the high level publishes nothing in [freezeFrom,
  double freezeFor = 0.0;        ///< freezeFrom + freezeFor) (a stalled high level)
  /// The final error measures the states with a positive entry here (the task's state weight,
  /// "the states the cost weighs"); empty: every state.
  VecX errorWeight;
};

/// One recorded row: time, state, input and (tube MPC) the tube centre and diag(Q).
struct TrajectoryRow {
  double t;
  std::vector<double> x, u, q, Qdiag;
};

struct TubeRow {
  int sample;
  double t;
  std::vector<double> q, Qdiag;
};

/// When something first went wrong in a run, and what: the cause a collapsed run reports first
/// (docs/run.md, "When a run collapses").
struct RunEvent {
  double t = INFINITY;  ///< simulated time [s]; INFINITY: it never happened
  int code = 0;         ///< the RtiStatus or CertifyStatus, where the event has one
  bool happened() const { return t < INFINITY; }
  void note(double time, int c = 0) {
    if (!happened()) {
      t = time;
      code = c;
    }
  }
};

/// What one run measured. Times in microseconds.
struct RunResult {
  double maxExcess = -INFINITY;       ///< max over fine steps and rows of C^T x - c
  std::vector<double> constraintMax;  ///< per row k: max over fine steps of C_k^T x - c_k
  double finalError = 0;              ///< |x - x_ref| at the end, over the weighed states
  /// The closed loop's tracking cost int (x - x_ref)^T diag(P) (x - x_ref) dt (the task's P), on
  /// the fine grid: what both controllers trade against safety, comparable run by run.
  double trackingCost = 0;
  int tubeExits = 0;  ///< fine steps inside the active tube's time range with
                      ///< (x-q)^T Q^-1 (x-q) > 1 + exitTol
  double maxTubeRatio = 0;
  int inputViolations = 0;        ///< fine steps with u outside U (by more than 1e-9)
  int samples = 0;                ///< MPC samples
  int rtiFailures = 0;            ///< samples whose RTI failed (published if its tube certified)
  int certificationFailures = 0;  ///< samples whose tube did not certify (none published)
  int handoverRejects = 0;        ///< of which: state outside the new tube at hand-over
  int fallbacks = 0;              ///< samples that published nothing (the last tube kept)
  int endlessTubes = 0;           ///< published tubes that end in the invariant set
  int handoverFailures = 0;       ///< samples with no initial set at hand-over (none expected)
  int invalidMeasurements = 0;    ///< samples whose measurement was not finite
  int handoverByMethod[3] = {0, 0, 0};  ///< initial sets by HandoverMethod (enclose, inherit, fuse)
  /// Why certification failed, by CertifyStatus (index 0 unused).
  int certifyFailureByCause[6] = {0, 0, 0, 0, 0, 0};
  int certifyFailureInTail = 0;  ///< of the certification failures: in the backup tail
  int frozenSamples = 0;         ///< samples skipped by ClosedLoopOptions::freezeFrom
  int tailSteps = 0;             ///< fine steps run on the backup tail of the active tube
  int terminalSteps = 0;         ///< fine steps in the invariant set after the active tube
  int expiredSteps = 0;          ///< fine steps past the end of the active tube (and its tail)
  int relaxedQps = 0;            ///< CE: RTIs whose QP was infeasible and solved relaxed
  int softenedSamples = 0;       ///< CE: samples whose plan has an active slack (> 1e-9)
  double maxSlack = 0;           ///< CE: largest slack of any plan [constraint units]
  RunEvent firstRtiFailure;      ///< code: RtiStatus
  RunEvent firstCertifyFailure;  ///< code: CertifyStatus
  RunEvent firstExpiry;          ///< the first fine step no tube covered
  RunEvent divergence;           ///< the state left every sensible scale (detail::diverged)
  std::vector<RtiInfo> rti;      ///< every RTI iteration
  std::vector<double> sampleUs;  ///< whole high-level sample (RTIs + certification)
  std::vector<double> certifyUs;
  std::vector<TrajectoryRow> rows;
  std::vector<TubeRow> tubes;
  bool violated() const { return maxExcess > 0; }
};

namespace detail {

template <int NW>
class DisturbanceSource {
 public:
  DisturbanceSource(const Ellipsoid<NW>& W, const ClosedLoopOptions& o)
      : W_(W),
        kind_(o.disturbance),
        scale_(o.scale),
        pw_(W,
            o.disturbance == SimDisturbance::Boundary ||
                    o.disturbance == SimDisturbance::Adversarial
                ? DisturbanceKind::Boundary
                : DisturbanceKind::Uniform,
            o.hold, o.seed) {}
  /// `push` is the direction in state-rate space to push along (adversarial mode).
  template <class Bm, class Vx>
  Vec<NW> at(double t, const Bm& B, const Vx& push) {
    if (kind_ == SimDisturbance::None) return W_.q;
    if (kind_ == SimDisturbance::Adversarial) {
      const Vec<NW> g = B.transpose() * push;
      const double n = std::sqrt(std::max(g.dot(W_.Q * g), 0.0));
      if (n > 0) return W_.q + scale_ * (W_.Q * g) / n;
    }
    return W_.q + scale_ * (pw_.at(t) - W_.q);
  }

 private:
  Ellipsoid<NW> W_;
  SimDisturbance kind_;
  double scale_;
  PiecewiseDisturbance<NW> pw_;
};

template <InputAffineModel M>
void constraintExcess(const M& m, const Vec<M::nx>& x, RunResult& r) {
  const auto& X = m.system().X;
  if (r.constraintMax.size() != static_cast<std::size_t>(X.count()))
    r.constraintMax.assign(static_cast<std::size_t>(X.count()), -INFINITY);
  for (int i = 0; i < X.count(); ++i) {
    const double v = X.C.col(i).dot(x) - X.c(i);
    r.maxExcess = std::max(r.maxExcess, v);
    r.constraintMax[static_cast<std::size_t>(i)] =
        std::max(r.constraintMax[static_cast<std::size_t>(i)], v);
  }
}

/// |x - xref| over the states with weight > 0 (every state for an empty weight).
template <int NX>
double finalError(const Vec<NX>& x, const VecX& xref, const VecX& weight) {
  double s = 0;
  for (int i = 0; i < NX; ++i)
    if (weight.size() == 0 || (i < weight.size() && weight(i) > 0))
      s += (x(i) - xref(i)) * (x(i) - xref(i));
  return std::sqrt(s);
}

/// (x - xref)^T diag(weight) (x - xref) (weight 1 for an empty weight).
template <int NX>
double weightedSquare(const Vec<NX>& x, const VecX& xref, const VecX& weight) {
  double s = 0;
  for (int i = 0; i < NX; ++i)
    s += (weight.size() == 0 ? 1.0 : weight(i)) * (x(i) - xref(i)) * (x(i) - xref(i));
  return s;
}

template <InputAffineModel M>
bool outsideBox(const M& m, const Vec<M::nu>& u) {
  const auto& U = m.system().U;
  return ((u - U.hi).array() > 1e-9).any() || ((U.lo - u).array() > 1e-9).any();
}

/// The low level's checks at one fine step of tube MPC, in the simulated and in the real-time
/// loop: input bounds, tube containment while the tube (or its tail) covers t, constraints.
/// g receives the gradient of the tube ratio (the adversarial disturbance's direction).
template <InputAffineModel M, int NX, int NU>
void checkTubeStep(const M& m, const PublishedTube<NX, NU>& tube, double t, const Vec<NX>& x,
                   const Vec<NU>& u, double exitTol, Vec<NX>& g, RunResult& r) {
  if (outsideBox(m, u)) ++r.inputViolations;
  const double ratio = tube.ratio(t, x, g);
  if (tube.covers(t)) {
    if (tube.inTerminal(t))
      ++r.terminalSteps;
    else if (t > tube.tailStart() + 1e-12)
      ++r.tailSteps;
    r.maxTubeRatio = std::max(r.maxTubeRatio, ratio);
    if (!(ratio <= 1.0 + exitTol)) ++r.tubeExits;
  } else if (tube.recovering(t) && tube.setRatio(x, g) <= 1.0) {
    ++r.terminalSteps;  // back inside the invariant set, under its law: it keeps the state there
  } else {
    ++r.expiredSteps;  // no tube promises anything here: counted, not an exit
    r.firstExpiry.note(t);
  }
  constraintExcess(m, x, r);
}

/// A state that is not finite or lies a thousand times further from x_ref than x0 did (and than
/// 1 in every unit): no controller is steering it any more. Checked once per MPC sample.
template <int NX>
bool diverged(const Vec<NX>& x, const VecX& x0, const VecX& xref) {
  if (!x.allFinite()) return true;
  const double start = (x0 - xref).template lpNorm<Eigen::Infinity>();
  return (x - xref).template lpNorm<Eigen::Infinity>() > 1e3 * (1.0 + start);
}

/// The fine-step counts of a closed loop: steps in all, per MPC sample, of delay, per record.
struct FineClock {
  FineClock(const ClosedLoopOptions& o, const LoopTiming& lt)
      : nFine(std::lround(o.duration / o.finePeriod)),
        perSample(std::max(1L, std::lround(lt.period / o.finePeriod))),
        delaySteps(std::lround(lt.delay / o.finePeriod)),
        recordSteps(o.recordEvery > 0 ? std::max(1L, std::lround(o.recordEvery / o.finePeriod))
                                      : 0) {}
  long nFine, perSample, delaySteps, recordSteps;
};

/// B = df/dw at x0: the direction of the adversarial disturbance (the quadrotor's enters
/// linearly, so B is exact there; elsewhere it is the linearisation at the start).
template <InputAffineModel M>
Mat<M::nx, M::nw> disturbanceMatrix(const M& m, const VecX& x0) {
  Mat<M::nx, M::nx> A;
  Mat<M::nx, M::nw> B;
  linearize(m, Vec<M::nx>(x0), m.system().W.q, A, B);
  return B;
}

// By coefficient: v may be strided (Q.diagonal()), where data() + i is not v(i).
template <int NX, class V>
std::vector<double> toStd(const V& v) {
  std::vector<double> out(v.size());
  for (Eigen::Index i = 0; i < v.size(); ++i) out[i] = v(i);
  return out;
}

}  // namespace detail

/// Tube MPC closed loop from x0. `ctrl` must have been started (TubeController::start) from x0
/// and `initial` must hold a certified tube from x0 at t = 0 (the low level's first tube).
template <class Dyn>
RunResult runTubeLoop(TubeController<Dyn>& ctrl, const PublishedTube<Dyn::nx, Dyn::nu>& initial,
                      const VecX& x0, const VecX& xref, const LoopTiming& lt,
                      const ClosedLoopOptions& o) {
  constexpr int nx = Dyn::nx, nu = Dyn::nu;
  const auto& m = ctrl.ocp().tubeDynamics().model();
  const auto& sys = m.system();
  RunResult r;
  PublishedTube<nx, nu> active = initial, back = initial;
  detail::DisturbanceSource<Dyn::nw> dist(sys.W, o);
  const Mat<nx, Dyn::nw> B = detail::disturbanceMatrix(m, x0);
  const double hf = o.finePeriod;
  const detail::FineClock clk(o, lt);
  Vec<nx> x = x0, q, g;
  Mat<nx, nx> Q;
  Vec<nu> u;
  typename PublishedTube<nx, nu>::Sample scratch;
  bool pending = false;
  long pendingAt = 0;
  const double delay = clk.delaySteps * hf;  // the simulated delay, on the fine grid
  for (long n = 0; n < clk.nFine; ++n) {
    const double t = n * hf;
    if (n % clk.perSample == 0 && t >= o.freezeFrom && t < o.freezeFrom + o.freezeFor) {
      ++r.samples;
      ++r.frozenSamples;
      ++r.fallbacks;
    } else if (n % clk.perSample == 0) {
      ++r.samples;
      if (detail::diverged<nx>(x, x0, xref)) r.divergence.note(t);
      Stopwatch sw;
      const TubeUpdate up = ctrl.update(t, VecX(x), {delay, &active}, back);
      r.sampleUs.push_back(sw.us());
      for (int i = 0; i < ctrl.iterationsDone(); ++i) r.rti.push_back(ctrl.iterationInfo(i));
      if (up == TubeUpdate::InvalidMeasurement) ++r.invalidMeasurements;
      if (up == TubeUpdate::HandoverFailed) ++r.handoverFailures;
      if (up != TubeUpdate::InvalidMeasurement && up != TubeUpdate::HandoverFailed) {
        ++r.handoverByMethod[static_cast<int>(ctrl.handoverMethod())];
        if (ctrl.rtiStatus() != RtiStatus::Ok) {
          ++r.rtiFailures;
          r.firstRtiFailure.note(t, static_cast<int>(ctrl.rtiStatus()));
        }
      }
      if (up == TubeUpdate::Published) {
        r.certifyUs.push_back(ctrl.certifyMicros());
        if (back.endless()) ++r.endlessTubes;
        pending = true;
        pendingAt = n + clk.delaySteps;
        if (o.recordTubes && clk.recordSteps)
          for (long s = 0; s * hf <= back.tailStart() - back.t0() + 1e-12; s += clk.recordSteps) {
            back.tubeAt(back.t0() + s * hf, q, Q);
            r.tubes.push_back({r.samples - 1, back.t0() + s * hf, detail::toStd<nx>(q),
                               detail::toStd<nx>(Q.diagonal())});
          }
      } else {
        ++r.fallbacks;
        if (up == TubeUpdate::CertificationFailed || up == TubeUpdate::RtiFailed) {
          ++r.certificationFailures;
          ++r.certifyFailureByCause[static_cast<int>(ctrl.certification().status)];
          r.firstCertifyFailure.note(t, static_cast<int>(ctrl.certification().status));
          if (ctrl.certification().interval >= ctrl.ocp().dims().N) ++r.certifyFailureInTail;
        }
      }
    }
    if (pending && n >= pendingAt) {
      pending = false;
      if (back.ratio(t, x, g) <= 1.0) {
        std::swap(active, back);
      } else {
        ++r.handoverRejects;
        ++r.fallbacks;
      }
    }
    active.feedback(t, x, u, scratch);
    detail::checkTubeStep(m, active, t, x, u, o.exitTol, g, r);
    if (clk.recordSteps && n % clk.recordSteps == 0) {
      active.tubeAt(t, q, Q);
      r.rows.push_back({t, detail::toStd<nx>(x), detail::toStd<nu>(u), detail::toStd<nx>(q),
                        detail::toStd<nx>(Q.diagonal())});
    }
    const Vec<Dyn::nw> w = dist.at(t, B, g);
    r.trackingCost += hf * detail::weightedSquare<nx>(x, xref, o.errorWeight);
    plantStep(m, x, u, w, hf);
  }
  detail::constraintExcess(m, x, r);
  if (detail::diverged<nx>(x, x0, xref)) r.divergence.note(o.duration);
  r.finalError = detail::finalError<nx>(x, xref, o.errorWeight);
  return r;
}

/// Certainty-equivalent closed loop from x0; `ctrl` must have been initialised from x0.
template <InputAffineModel M>
RunResult runCeLoop(CeController<M>& ctrl, const M& m, const VecX& x0, const VecX& xref,
                    const LoopTiming& lt, const ClosedLoopOptions& o) {
  constexpr int nx = M::nx, nu = M::nu;
  const auto& sys = m.system();
  RunResult r;
  detail::DisturbanceSource<M::nw> dist(sys.W, o);
  const Mat<nx, M::nw> B = detail::disturbanceMatrix(m, x0);
  // Adversarial for CE: push along the constraint normals (towards the wall).
  Vec<nx> push = Vec<nx>::Zero();
  for (int i = 0; i < sys.X.count(); ++i) push += sys.X.C.col(i);
  const double hf = o.finePeriod;
  const detail::FineClock clk(o, lt);
  Vec<nx> x = x0;
  Vec<nu> u = ctrl.input(), pendingU = u;
  bool pending = false;
  long pendingAt = 0;
  for (long n = 0; n < clk.nFine; ++n) {
    const double t = n * hf;
    if (n % clk.perSample == 0) {
      ++r.samples;
      if (detail::diverged<nx>(x, x0, xref)) r.divergence.note(t);
      Stopwatch sw;
      const CeSample cs = ctrl.update(VecX(x));
      r.sampleUs.push_back(sw.us());
      for (int i = 0; i < ctrl.iterationsDone(); ++i) {
        r.rti.push_back(ctrl.iterationInfo(i));
        r.relaxedQps += ctrl.iterationInfo(i).relaxed ? 1 : 0;
      }
      r.softenedSamples += cs.softened ? 1 : 0;
      r.maxSlack = std::max(r.maxSlack, cs.maxSlack);
      if (!cs) {
        ++r.rtiFailures;
        ++r.fallbacks;
        r.firstRtiFailure.note(t, static_cast<int>(cs.status));
      }
      pendingU = ctrl.input();
      pending = true;
      pendingAt = n + clk.delaySteps;
    }
    if (pending && n >= pendingAt) {
      u = pendingU;
      pending = false;
    }
    if (detail::outsideBox(m, u)) ++r.inputViolations;
    detail::constraintExcess(m, x, r);
    if (clk.recordSteps && n % clk.recordSteps == 0)
      r.rows.push_back({t, detail::toStd<nx>(x), detail::toStd<nu>(u), {}, {}});
    const Vec<M::nw> w = dist.at(t, B, push);
    r.trackingCost += hf * detail::weightedSquare<nx>(x, xref, o.errorWeight);
    plantStep(m, x, u, w, hf);
  }
  detail::constraintExcess(m, x, r);
  if (detail::diverged<nx>(x, x0, xref)) r.divergence.note(o.duration);
  r.finalError = detail::finalError<nx>(x, xref, o.errorWeight);
  return r;
}

}  // namespace tubempc
