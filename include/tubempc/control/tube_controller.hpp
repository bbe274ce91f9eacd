// The high level of the hierarchical controller (method section 5): per MPC sample, `iterations`
// real-time iterations of the tube OCP from the newest measurement, then certification of the
// re-integrated tube (control/tube_certify.hpp) before it is handed to the low level. A failed
// RTI or certification publishes nothing: the low level keeps the last certified tube, whose
// feedback law stays valid while the state is inside it. update() allocates nothing.
// With a computation delay d the tube starts at t + d from an initial set that holds the
// state there by construction (control/handover.hpp, docs/handover.md), and it carries its
// certified backup tail (control/tube_certify.hpp).
// In the zero-order mode (TubeControllerOptions::zeroOrder, method section 10) each sample keeps
// (lambda, kappa, K) of the last solution, propagates Q along the last centre path, and
// solves only the centre problem (ocp/zero_order_ocp.hpp) with the constraints tightened by
// that Q; its tube is certified and handed over exactly as in the full mode.
// "method" = docs/method.md, the project's method page.
#pragma once
#include <array>
#include <vector>

#include "tubempc/control/handover.hpp"
#include "tubempc/control/tube_certify.hpp"
#include "tubempc/control/tube_init.hpp"
#include "tubempc/core/ellipsoid.hpp"
#include "tubempc/core/timer.hpp"
#include "tubempc/ocp/tube_ocp.hpp"
#include "tubempc/ocp/zero_order_ocp.hpp"
#include "tubempc/rti/rti_solver.hpp"

namespace tubempc {

/// What initialise() found from x0: the reduced-problem controls (the initial suboptimal tube
/// of the paper's Fig. 3), the regularisation references and the full-problem start.
struct TubeStart {
  VecX x0;
  std::vector<VecX> reduced, references, controls;
  RtiStatus sqpStatus = RtiStatus::NotPrepared;  ///< how the offline SQP ended
  int sqpIterations = 0;
  bool usedReduced = false;  ///< the SQP's result failed certification: controls = reduced
};

/// Published: the tube certified (the RTI itself may have failed: rtiStatus()). RtiFailed: the
/// RTI failed and the tube of its kept controls did not certify. CertificationFailed: the RTI
/// succeeded, its tube did not certify. InvalidMeasurement: the state is not finite (nothing
/// was computed). HandoverFailed: no initial set holding the state at hand-over was found.
enum class TubeUpdate : std::uint8_t {
  Published,
  RtiFailed,
  CertificationFailed,
  InvalidMeasurement,
  HandoverFailed
};

inline const char* to_string(TubeUpdate u) {
  switch (u) {
    case TubeUpdate::Published:
      return "published";
    case TubeUpdate::RtiFailed:
      return "RTI failed";
    case TubeUpdate::CertificationFailed:
      return "certification failed";
    case TubeUpdate::InvalidMeasurement:
      return "invalid measurement";
    case TubeUpdate::HandoverFailed:
      return "no hand-over set";
  }
  return "?";
}

/// The offline SQP for the tube OCP (initialise(), `tubempc validate`): rolled-out nodes,
/// damped BFGS Hessian (Gauss-Newton has no curvature for trace(P Q)), trust region and merit
/// line search, converged when the step and the gaps are below 1e-8 (docs/solver.md).
inline RtiOptions tubeSqpOptions() {
  RtiOptions o;
  o.rolloutNodes = true;
  o.meritLineSearch = true;
  o.hessian = HessianKind::Bfgs;
  o.trustRadius = 0.3;
  o.sqpTol = 1e-8;
  return o;
}

/// The start SQP of the controller: tubeSqpOptions() with a trust radius of 0.03. On the
/// quadrotor with terminal ingredients a radius ten times larger steps into a linearisation
/// whose QP is infeasible within a few iterations; 0.03 keeps descending.
inline RtiOptions tubeStartSqpOptions() {
  RtiOptions o = tubeSqpOptions();
  o.trustRadius = 0.03;
  return o;
}

struct TubeControllerOptions {
  int iterations = 1;         ///< SQP iterations per sample (1 = RTI)
  bool shift = true;          ///< shift the previous solution before each sample
  int perInterval = 200;      ///< certification grid: RK4 steps per hold interval
  int startIterations = 100;  ///< at most this many offline SQP iterations at initialise()
  RtiOptions startSqp = tubeStartSqpOptions();     ///< options of that offline SQP
  HandoverMethod handover = HandoverMethod::Fuse;  ///< initial set under a delay
  BackupTail tail;  ///< certified backup tail published with every tube (none: 0 intervals)
  /// The zero-order mode (method section 10): the centre problem with fixed gains instead of
  /// the full tube OCP at each sample; initialise() still solves the full problem once.
  bool zeroOrder = false;
  /// Zero-order mode: (lambda, kappa) of each interval from the heuristics of method section 4
  /// at the interval's start on the propagated tube (true), or kept from the start tube with K.
  bool zeroOrderHeuristicMultipliers = true;
};

/// What the low level does while the high level computes one sample: it runs `active` (if
/// known) for `delay` seconds, after which the new tube takes over.
template <int NX, int NU>
struct HandoverContext {
  double delay = 0.0;
  const PublishedTube<NX, NU>* active = nullptr;
};

template <class Dyn>
class TubeController {
 public:
  using Ocp = TubeOcp<Dyn>;
  using Layout = typename Dyn::Layout;
  static constexpr int nx = Dyn::nx, nu = Dyn::nu, nz = Dyn::nz, nv = Dyn::nv;
  static constexpr int kMaxIterations = 16;

  TubeController(const Ocp& ocp, const RtiOptions& rti, const TubeControllerOptions& o)
      : ocp_(ocp),
        opt_(o),
        rtiOpt_(rti),
        rti_(ocp_, rti),
        zoOcp_(ocp_),
        zoRti_(zoOcp_, zeroOrderRtiOptions(rti)) {
    if (o.iterations < 1 || o.iterations > kMaxIterations)
      throw InvalidInput("tube controller: iterations must be in 1.." +
                         std::to_string(kMaxIterations));
    if (o.perInterval < 1) throw InvalidInput("tube controller: perInterval must be >= 1");
    if (o.tail.intervals < 0 || o.tail.perInterval < 1 ||
        (o.tail.intervals > 0 && (o.tail.input.size() != nu || !o.tail.input.allFinite())))
      throw InvalidInput("tube controller: the backup tail needs nu finite inputs and a grid");
    if (const char* why = ZeroOrderOcp<Dyn>::unsupported(ocp_.settings()); o.zeroOrder && why)
      throw InvalidInput(std::string("tube controller: ") + why);
    const TubeOcpSettings& ts = ocp_.settings();
    zoBounds_.lambdaMin = ts.lambdaMin;  // the heuristics within the OCP's bounds
    zoBounds_.lambdaMax = ts.lambdaMax;
    zoBounds_.kappaMin = ts.kappaMin;
    zoBounds_.kappaMax = ts.kappaMax;
    z0_.setZero();
    const int N = ocp_.dims().N;
    tubeControls_.assign(N, Vec<nv>::Zero());
    Qnodes_.assign(N * ocp_.dims().steps + 1, Mat<nx, nx>::Zero());
    Knodes_.assign(N, Mat<nu, nx>::Zero());
    prepareTerminal();
  }
  TubeController(const TubeController&) = delete;  // rti_ refers to ocp_
  TubeController& operator=(const TubeController&) = delete;

  /// The initial guess of method section 4 from the centre inputs (certainty-equivalent
  /// controls), then startIterations of the full problem; applied to this controller and
  /// returned for start() of others (Monte Carlo runs from the same x0). `startTube`, when
  /// given, receives the certified tube of the start controls (the low level's first tube).
  /// Throws InvalidInput when no tube can be started from x0 (the reduced problem or the full
  /// SQP fails, or no start tube certifies).
  TubeStart initialise(const VecX& x0, const std::vector<VecX>& centreInputs,
                       PublishedTube<nx, nu>* startTube = nullptr) {
    if (centreInputs.size() < static_cast<std::size_t>(ocp_.dims().N))
      throw InvalidInput("tube controller: no certainty-equivalent solution from x0");
    const TubeInit<Dyn> init = initialiseTube(ocp_, x0, centreInputs, rtiOpt_, 30);
    if (init.status != TubeInitStatus::Ok)
      throw InvalidInput(std::string("tube controller: cannot start a tube from x0 (") +
                         to_string(init.status) + ": " + init.detail + ")");
    ocp_.resetInitialShape();
    TubeStart s;
    s.x0 = x0;
    s.reduced = init.reduced;
    // The offline SQP improves the reduced solution; a start it leaves uncertifiable (a QP
    // that turned infeasible, a step into a violation) is replaced by the reduced one.
    RtiSolver<Ocp> offline(ocp_, opt_.startSqp);
    if (!offline.setControls(x0, init.reduced))
      throw InvalidInput("tube controller: the initial tube leaves the domain");
    s.sqpStatus = offline.sqp(x0, opt_.startIterations);
    s.sqpIterations = offline.iterations();
    PublishedTube<nx, nu> local;
    if (!startTube) local = makeBuffer();
    PublishedTube<nx, nu>& buf = startTube ? *startTube : local;
    s.controls = offline.controls();
    if (certify(0.0, x0, s.controls, buf).status != CertifyStatus::Ok) {
      s.controls = init.reduced;
      s.usedReduced = true;
      const CertifyReport rep = certify(0.0, x0, s.controls, buf);
      if (rep.status != CertifyStatus::Ok)
        throw InvalidInput(std::string("infeasible start: the initial tube from x0 fails "
                                       "certification (") +
                           to_string(rep.status) + " in interval " + std::to_string(rep.interval) +
                           ", worst (7) excess " + std::to_string(rep.worstInput) +
                           ", worst (10) excess " + std::to_string(rep.worstState) + ")");
    }
    // Fixed anchors of the regularisation (method section 7): (lambda, kappa, K) at the
    // heuristic values of method section 4 along the start trajectory, the centre inputs at
    // u_ref. A proximal term (the last solution as reference) lets the gains drift: on the
    // quadrotor at hover |K| kept falling, the tube grew, and in long flights the backup
    // tail's (7) failed certification (docs/handover.md, "Long runs").
    for (int k = 0; k < ocp_.dims().N; ++k) {
      ref_ = ocp_.reference(k);
      ref_.segment(Dyn::Layout::kUx, nu) = ocp_.settings().uref;
      ocp_.setReference(k, ref_);
      s.references.push_back(ref_);
    }
    if (!rti_.setControls(x0, s.controls))
      throw InvalidInput("tube controller: the start tube leaves the domain");
    startZeroOrder(x0, s.controls);
    first_ = true;
    prepared_ = false;
    return s;
  }

  /// Starts from a result of initialise() (of this or an identically configured controller).
  void start(const TubeStart& s) {
    ocp_.resetInitialShape();
    for (int k = 0; k < ocp_.dims().N; ++k) ocp_.setReference(k, s.references[k]);
    if (!rti_.setControls(s.x0, s.controls))
      throw InvalidInput("tube controller: the start tube leaves the domain");
    startZeroOrder(s.x0, s.controls);
    first_ = true;
    prepared_ = false;
  }

  /// The preparation phase of the next sample (docs/method.md section 7), which needs no
  /// measurement: the shift and, in the full mode, the first RTI's linearisation (the
  /// zero-order mode prepares the shift only: its propagation starts from the measured initial
  /// set). update() runs it when it was not called; calling it early keeps it out of the
  /// feedback latency. Idempotent until update().
  RtiStatus prepare() {
    if (prepared_) return prepStatus_;
    prepared_ = true;
    prepStatus_ = RtiStatus::Ok;
    const bool shift = opt_.shift && !first_;
    first_ = false;
    if (opt_.zeroOrder) {
      if (shift) shiftZeroOrder();
    } else {
      if (shift) rti_.shift();
      prepStatus_ = rti_.prepare();
    }
    return prepStatus_;
  }

  /// One MPC sample from measurement x at absolute time t, handed over at once.
  TubeUpdate update(double t, const VecX& x, PublishedTube<nx, nu>& out) {
    return update(t, x, HandoverContext<nx, nu>{}, out);
  }

  /// One MPC sample from measurement x at absolute time t, handed over at t + ho.delay; on
  /// Published `out` holds the certified tube (horizon plus backup tail) starting at t +
  /// ho.delay from an initial set that holds the state there (docs/handover.md). A failed
  /// certification may have overwritten `out`: pass the back buffer, never the live one.
  TubeUpdate update(double t, const VecX& x, const HandoverContext<nx, nu>& ho,
                    PublishedTube<nx, nu>& out) {
    Stopwatch sw;
    iterationsDone_ = 0;
    tRti_ = tCertify_ = 0;
    if (x.size() != nx || !x.allFinite()) {
      rtiStatus_ = RtiStatus::InvalidMeasurement;
      return TubeUpdate::InvalidMeasurement;
    }
    if (!initialSet(t, x, ho)) {
      rtiStatus_ = RtiStatus::NotPrepared;
      return TubeUpdate::HandoverFailed;
    }
    ocp_.setInitialShape(Q0_);
    xm_ = q0_;
    ocp_.embed(xm_, zx_);
    z0_ = zx_;
    prepare();  // nothing of it depends on the measurement or the initial set
    prepared_ = false;
    const RtiStatus st = opt_.zeroOrder ? zeroOrderIterations() : fullIterations();
    rtiStatus_ = st;
    tRti_ = sw.us();
    Stopwatch sc;
    cert_ = opt_.zeroOrder ? certifyFromZ0(tubeControls_, t + ho.delay, out)
                           : certifyFromZ0(rti_.controls(), t + ho.delay, out);
    tCertify_ = sc.us();
    if (cert_.status == CertifyStatus::Ok) return TubeUpdate::Published;
    return st == RtiStatus::Ok ? TubeUpdate::CertificationFailed : TubeUpdate::RtiFailed;
  }

  /// Certifies given controls from x without an RTI (e.g. the initial tube of Fig. 3).
  CertifyReport certify(double t, const VecX& x, const std::vector<VecX>& controls,
                        PublishedTube<nx, nu>& out) {
    ocp_.resetInitialShape();
    ocp_.embed(x, zx_);
    z0_ = zx_;
    return certifyFromZ0(controls, t, out);
  }

  /// A publication buffer: the horizon plus the backup tail.
  PublishedTube<nx, nu> makeBuffer() const {
    return PublishedTube<nx, nu>(ocp_.dims().N, opt_.perInterval, opt_.tail.intervals,
                                 opt_.tail.perInterval);
  }
  /// The construction that gave the last sample's initial set, and that set.
  HandoverMethod handoverMethod() const { return used_; }
  const Vec<nx>& initialCentre() const { return q0_; }
  const Mat<nx, nx>& initialShape() const { return Q0_; }
  const Ocp& ocp() const { return ocp_; }
  const RtiSolver<Ocp>& solver() const { return rti_; }
  /// The centre input of the first interval of the last sample's solution (either mode).
  Vec<nu> firstCentreInput() const {
    return opt_.zeroOrder ? Vec<nu>(zoRti_.controls()[0])
                          : Vec<nu>(rti_.controls()[0].template segment<nu>(Layout::kUx));
  }
  /// The tube controls (lambda, kappa, u_x, K) of the last zero-order sample.
  const std::vector<Vec<nv>>& zeroOrderControls() const { return tubeControls_; }
  const ZeroOrderOcp<Dyn>& zeroOrderOcp() const { return zoOcp_; }
  /// Zero-order propagations so far that ended early and held their last Q (propagate()).
  long heldPropagations() const { return heldPropagations_; }
  int iterationsDone() const { return iterationsDone_; }
  const RtiInfo& iterationInfo(int i) const { return info_[static_cast<std::size_t>(i)]; }
  RtiStatus rtiStatus() const { return rtiStatus_; }
  const CertifyReport& certification() const { return cert_; }
  double rtiMicros() const { return tRti_; }
  double certifyMicros() const { return tCertify_; }

 private:
  // The centre solver's options: the caller's QP options and relaxation, without the tube's
  // rollout, merit line search and trust region (the centre problem has no Q to keep positive
  // definite; certification judges the step).
  static RtiOptions zeroOrderRtiOptions(const RtiOptions& rti) {
    RtiOptions o;
    o.qp = rti.qp;
    o.levenbergMarquardt = rti.levenbergMarquardt;
    o.relaxInfeasible = rti.relaxInfeasible;
    return o;
  }
  // The full mode's iterations of one sample. With a trust region a rejected step is retried
  // from the same point, smaller; any other failure ends the sample's iterations. Either way
  // the solver keeps its last accepted controls, and those are what certification checks: a
  // failed RTI still publishes when the tube of its kept (shifted) controls certifies from the
  // new initial set.
  RtiStatus fullIterations() {
    RtiStatus st = RtiStatus::Ok;
    for (int it = 0; it < opt_.iterations; ++it) {
      st = it == 0 ? prepStatus_ : rti_.prepare();
      if (st == RtiStatus::Ok) st = rti_.feedback(xm_);
      info_[static_cast<std::size_t>(it)] = rti_.info();
      ++iterationsDone_;
      if (st == RtiStatus::StepRejected && rtiOpt_.trustRadius > 0) continue;
      if (st != RtiStatus::Ok) break;
    }
    return st;
  }
  // The zero-order start (set-up): the start controls' gains, their centre inputs.
  void startZeroOrder(const VecX& x0, const std::vector<VecX>& controls) {
    std::vector<VecX> centre;
    for (int k = 0; k < ocp_.dims().N; ++k) {
      tubeControls_[k] = controls[k];
      centre.push_back(controls[k].segment(Layout::kUx, nu));
    }
    zoRti_.setControls(x0, centre);
  }
  // One zero-order sample (method section 10): shift, then per iteration propagate Q along the
  // centre path of the current controls with the fixed gains, set the back-offs and run one
  // RTI of the centre problem. tubeControls_ receives the new centre inputs. The shift moves K
  // (and fixed multipliers) with the horizon; heuristic (lambda, kappa) stay per interval,
  // propagate() recomputes them.
  RtiStatus zeroOrderIterations() {
    RtiStatus st = RtiStatus::Ok;
    for (int it = 0; it < opt_.iterations; ++it) {
      Stopwatch sp;
      const bool ok = propagate() && zoOcp_.setBackoffs(Qnodes_, Knodes_);
      const double tp = sp.us();
      if (ok) {
        st = zoRti_.prepare();
        if (st == RtiStatus::Ok) st = zoRti_.feedback(xm_);
        info_[static_cast<std::size_t>(it)] = zoRti_.info();
      } else {
        st = RtiStatus::IntegrationFailed;
        info_[static_cast<std::size_t>(it)] = RtiInfo{};
        info_[static_cast<std::size_t>(it)].status = st;
      }
      RtiInfo& inf = info_[static_cast<std::size_t>(it)];
      inf.tIntegrate += tp;
      inf.tPrepare += tp;
      ++iterationsDone_;
      if (st != RtiStatus::Ok) break;
    }
    packTubeControls();
    return st;
  }
  // The zero-order shift: the centre plan, and K (and fixed multipliers) with the horizon.
  void shiftZeroOrder() {
    zoRti_.shift();
    const int nk = nu * nx, from = opt_.zeroOrderHeuristicMultipliers ? Layout::kK : 0;
    for (int k = 0; k + 1 < ocp_.dims().N; ++k)
      tubeControls_[k].tail(nk + Layout::kK - from) =
          tubeControls_[k + 1].tail(nk + Layout::kK - from);
  }
  // The centre solver's current inputs into the tube controls.
  void packTubeControls() {
    for (int k = 0; k < ocp_.dims().N; ++k)
      tubeControls_[k].template segment<nu>(Layout::kUx) = zoRti_.controls()[k];
  }
  // Q at the N steps + 1 RK4 nodes of the centre problem's grid: the tube ODE from z0_ with
  // the fixed gains and the centre solver's current inputs, (lambda, kappa) from the
  // heuristics at each interval's start (or fixed). Where the ODE is undefined (the bounder's
  // domain left, Q no longer finite) the last defined Q is held to the end: the centre problem
  // still steers away from the constraints that node saw, and certification judges the tube.
  // Failing the RTI there instead left the CSTR's samples on the previous plan, each of
  // which then failed certification.
  bool propagate() {
    packTubeControls();
    const int N = ocp_.dims().N, S = ocp_.dims().steps;
    const double h = ocp_.dims().dt / S;
    const auto& dyn = ocp_.tubeDynamics();
    const auto& sys = dyn.model().system();
    Vec<nz> z = z0_, zn;
    unpackSym<nx>(z.template tail<Dyn::nQ>(), Qnodes_[0]);
    const auto holdFrom = [&](int k, int node) {
      for (int j = node; j <= N * S; ++j) Qnodes_[j] = Qnodes_[node - 1];
      for (int i = k; i < N; ++i) Layout::unpackK(tubeControls_[i], Knodes_[i]);
      ++heldPropagations_;
      return true;
    };
    for (int k = 0; k < N; ++k) {
      Vec<nv>& v = tubeControls_[k];
      if (opt_.zeroOrderHeuristicMultipliers) {
        const Mat<nx, nx>& Q = Qnodes_[k * S];
        const Vec<nx> q = z.template head<nx>();
        Mat<nx, nx> A, Om;
        Mat<nx, Dyn::nw> B;
        linearize(dyn.model(), q, sys.W.q, A, B);
        Mat<nu, nx> K;
        Layout::unpackK(v, K);
        if (!dyn.template bound<double>(q, Q, Vec<nu>(v.template segment<nu>(Layout::kUx)), K, Om))
          return holdFrom(k, k * S + 1);
        v(Layout::kLambda) = heuristicLambda<nx, Dyn::nw>(B, sys.W.Q, Q, zoBounds_);
        v(Layout::kKappa) = heuristicKappa<nx>(Om, Q, zoBounds_);
      }
      Layout::unpackK(v, Knodes_[k]);
      const auto F = [&](const Vec<nz>& zz, Vec<nz>& zd) {
        return dyn.template rhs<double>(zz, v, zd);
      };
      for (int s = 1; s <= S; ++s) {
        if (!rk4Step<nz>(F, z, h, zn) || !zn.allFinite()) return holdFrom(k, k * S + s);
        z = zn;
        unpackSym<nx>(z.template tail<Dyn::nQ>(), Qnodes_[k * S + s]);
      }
    }
    return true;
  }

  // The invariant set of tube.terminal_set with its law, prepared once (set-up: may allocate).
  void prepareTerminal() {
    const auto& ts = ocp_.settings().terminalSet;
    using Mode = TubeOcpSettings::TerminalSet::Mode;
    if (ts.mode == Mode::None || ts.input.size() != nu || ts.gain.rows() != nu ||
        ts.gain.cols() != nx || ts.centre.size() != nx || ts.shape.rows() != nx ||
        ts.shape.cols() != nx)
      return;
    const Vec<nx> c = ts.centre;
    termShape_ = ts.shape;
    termLlt_.compute(termShape_);
    if (termLlt_.info() != Eigen::Success) return;
    const Vec<nu> u = ts.input;
    const Mat<nu, nx> K = ts.gain;
    Mat<nx, nu> G;
    ocp_.tubeDynamics().template gain<double>(c, G);
    hasTerm_ = prepareFeedback<nx, nu>(c, termShape_, u, K, G, termSample_);
  }
  // The published tube of `controls` from z0_ at t0 (certifyTube), carrying the invariant set
  // from where a cross-section at an interval's end lies inside it (docs/invariant.md, "The
  // invariant set as the backup"): from there the law keeps the state in the set for every
  // admissible disturbance, so the backup never runs out. The gauge's margin absorbs
  // round-off; its centre term alone (one triangular solve) rules out most cross-sections
  // before the eigenvalue solve.
  template <class Controls>
  CertifyReport certifyFromZ0(const Controls& controls, double t0, PublishedTube<nx, nu>& out) {
    const auto inside = [&](const Vec<nx>& q, const Mat<nx, nx>& Q) {
      if (!hasTerm_ || !(termLlt_.matrixL().solve(q - termSample_.q).norm() < 1.0 - 1e-9))
        return false;
      return containmentGauge<nx>(q, Q, termSample_.q, termLlt_) <= 1.0 - 1e-9;
    };
    CertifyReport rep = certifyTube(ocp_.tubeDynamics(), z0_, controls, ocp_.dims().N,
                                    ocp_.dims().dt, t0, ++id_, out, opt_.tail, inside);
    if (rep.status == CertifyStatus::Ok && rep.setAfter > 0 &&
        !out.setTerminal(termSample_, termShape_, rep.setAfter))
      rep.setAfter = 0;
    if (rep.status == CertifyStatus::Ok && rep.setAfter == 0 && hasTerm_)
      out.setRecovery(termSample_, termShape_);
    return rep;
  }

  // The initial set E(q0_, Q0_) at t + d (control/handover.hpp): the construction of
  // opt_.handover, or the other one where it is not available.
  bool initialSet(double t, const VecX& x, const HandoverContext<nx, nu>& ho) {
    const Vec<nx> xh = x;
    const double eps = ocp_.settings().eps;
    if (!(ho.delay > 0)) {
      q0_ = xh;
      Q0_ = eps * Mat<nx, nx>::Identity();
      used_ = HandoverMethod::Enclose;
      return true;
    }
    const auto& m = ocp_.tubeDynamics().model();
    const auto& U = m.system().U;
    const PublishedTube<nx, nu>* a = ho.active;
    const bool covers = a && a->covers(t) && a->covers(t + ho.delay);
    Box<nu> ub{U.lo, U.hi};
    if (covers) {
      Vec<nu> lo, hi;
      a->inputEnvelope(t, t + ho.delay, lo, hi);
      ub.lo = lo.cwiseMax(U.lo).cwiseMin(U.hi);
      ub.hi = hi.cwiseMin(U.hi).cwiseMax(ub.lo);
    }
    Box<nx> path, end;
    Vec<nx> qe, qi, g;
    Mat<nx, nx> Qe, Qi;
    const bool haveE = encloseMotion(m, xh, ho.delay, ub, path, end);
    if (haveE) {
      qe = end.mid();
      Qe = boxEllipsoid<nx>(end.rad(), eps);
    }
    const bool haveI = covers && a->ratio(t, xh, g) <= 1.0;
    if (haveI) a->tubeAt(t + ho.delay, qi, Qi);
    const HandoverMethod want = opt_.handover;
    if (haveE && haveI && want == HandoverMethod::Fuse) {
      if (fuseEllipsoids<nx>(qe, Qe, qi, Qi, q0_, Q0_)) {
        used_ = HandoverMethod::Fuse;
      } else {  // numerically empty intersection: the smaller of the two, both valid
        const bool inherit = Qi.trace() < Qe.trace();
        q0_ = inherit ? qi : qe;
        Q0_ = inherit ? Qi : Qe;
        used_ = inherit ? HandoverMethod::Inherit : HandoverMethod::Enclose;
      }
    } else if (haveI && (want != HandoverMethod::Enclose || !haveE)) {
      q0_ = qi;
      Q0_ = Qi;
      used_ = HandoverMethod::Inherit;
    } else if (haveE) {
      q0_ = qe;
      Q0_ = Qe;
      used_ = HandoverMethod::Enclose;
    } else {
      return false;
    }
    Q0_ *= 1.0 + 1e-9;  // round-off in the constructions
    return true;
  }

  Ocp ocp_;
  TubeControllerOptions opt_;
  RtiOptions rtiOpt_;
  RtiSolver<Ocp> rti_;
  ZeroOrderOcp<Dyn> zoOcp_;             ///< the centre problem of the zero-order mode
  RtiSolver<ZeroOrderOcp<Dyn>> zoRti_;  ///< its solver (refers to zoOcp_)
  std::vector<Vec<nv>> tubeControls_;   ///< (lambda, kappa, u_x, K): K fixed, u_x the centre's
  std::vector<Mat<nx, nx>> Qnodes_;     ///< the propagated Q at the RK4 nodes
  std::vector<Mat<nu, nx>> Knodes_;     ///< K per interval
  HeuristicOptions zoBounds_;           ///< bounds of the heuristic (lambda, kappa)
  long heldPropagations_ = 0;
  std::array<RtiInfo, kMaxIterations> info_{};
  int iterationsDone_ = 0;
  RtiStatus rtiStatus_ = RtiStatus::NotPrepared;
  CertifyReport cert_;
  double tRti_ = 0, tCertify_ = 0;
  bool first_ = true;
  bool prepared_ = false;  // prepare() ran for the coming sample
  RtiStatus prepStatus_ = RtiStatus::NotPrepared;
  std::uint64_t id_ = 0;
  bool hasTerm_ = false;
  FeedbackSample<nx, nu> termSample_;
  Mat<nx, nx> termShape_ = Mat<nx, nx>::Zero();
  Eigen::LLT<Mat<nx, nx>> termLlt_;
  VecX ref_ = VecX::Zero(Dyn::nv), zx_ = VecX::Zero(nz), xm_ = VecX::Zero(nx);
  Vec<nz> z0_;
  Vec<nx> q0_ = Vec<nx>::Zero();
  Mat<nx, nx> Q0_ = Mat<nx, nx>::Identity();
  HandoverMethod used_ = HandoverMethod::Enclose;
};

}  // namespace tubempc
