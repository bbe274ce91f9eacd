// Certainty-equivalent MPC in the same harness: per sample, `iterations` real-time
// iterations from the newest measurement; the first control is applied with a zero-order
// hold. A failed RTI applies the previous plan's next control (the solver keeps its shifted
// controls on failure), never a control held past the interval it was planned for.
//
// With soft state constraints (ce_ocp.hpp: exact L1 slacks appended to the controls) only the
// first nu entries of the first control are applied. Every sample reports whether an RTI needed the
// relaxed QP (RtiOptions::relaxInfeasible) and whether the plan it leaves has an active slack.
#pragma once
#include <algorithm>
#include <array>
#include <vector>

#include "tubempc/core/timer.hpp"
#include "tubempc/ocp/ce_ocp.hpp"
#include "tubempc/rti/rti_solver.hpp"

namespace tubempc {

/// What one sample of CeController did.
struct CeSample {
  /// Ok, or why the sample failed: InvalidMeasurement (a NaN / inf entry: nothing solved,
  /// the previous input kept) or the failing RTI's status (the shifted plan's next control).
  RtiStatus status = RtiStatus::Ok;
  bool relaxed = false;   ///< an RTI of the sample solved the relaxed QP (infeasible QP)
  bool softened = false;  ///< the plan has a slack above kSlackTol: it cuts into a constraint
  double maxSlack = 0;    ///< the plan's largest slack (0 with hard constraints)
  explicit operator bool() const { return status == RtiStatus::Ok; }
};

template <InputAffineModel M>
class CeController {
 public:
  using Ocp = CeOcp<M>;
  static constexpr int nu = M::nu;
  static constexpr int kMaxIterations = 16;
  static constexpr double kSlackTol = 1e-9;  ///< a slack above this counts as active

  CeController(const Ocp& ocp, const RtiOptions& rti, int iterations, bool shift)
      : ocp_(ocp), rti_(ocp_, rti), iterations_(iterations), shift_(shift) {
    if (iterations < 1 || iterations > kMaxIterations)
      throw InvalidInput("ce controller: iterations must be in 1.." +
                         std::to_string(kMaxIterations));
    u_ = ocp_.settings().uref;
  }
  CeController(const CeController&) = delete;  // rti_ refers to ocp_
  CeController& operator=(const CeController&) = delete;

  /// Starts from the reference input and converges from x0 (offline). Throws when the
  /// certainty-equivalent problem has no solution from x0.
  void initialise(const VecX& x0, int sqpIterations = 50) {
    const std::vector<VecX> u(ocp_.dims().N, ocp_.startControl());
    if (!rti_.setControls(x0, u) || rti_.sqp(x0, sqpIterations) != RtiStatus::Ok)
      throw InvalidInput("ce controller: the certainty-equivalent OCP fails from x0");
    first_ = true;
    prepared_ = false;
    u_ = rti_.controls()[0].head(nu);
    relaxedSamples_ = softenedSamples_ = 0;
  }

  /// The preparation phase of the next sample (docs/method.md section 7): the shift and the
  /// first RTI's linearisation, which need no measurement. update() runs it when it was not
  /// called; calling it early keeps it out of the feedback latency. Idempotent until update().
  RtiStatus prepare() {
    if (prepared_) return prepStatus_;
    if (shift_ && !first_) rti_.shift();  // keeps the plan aligned with time in any case
    first_ = false;
    prepared_ = true;
    prepStatus_ = rti_.prepare();
    return prepStatus_;
  }

  /// One sample from measurement x (prepare() first, if it was not called). On failure
  /// (returned status not Ok) input() is the first control of the shifted previous plan, or the
  /// previous input if x is not finite.
  CeSample update(const VecX& x) {
    iterationsDone_ = 0;
    last_ = CeSample{};
    if (!x.allFinite()) {
      if (!prepared_ && shift_ && !first_) rti_.shift();  // the sample passes either way
      first_ = prepared_ = false;
      last_.status = RtiStatus::InvalidMeasurement;
      return last_;
    }
    prepare();
    prepared_ = false;
    for (int it = 0; it < iterations_; ++it) {
      last_.status = it == 0 ? prepStatus_ : rti_.prepare();
      if (last_.status == RtiStatus::Ok) last_.status = rti_.feedback(x);
      const RtiInfo& info = rti_.info();
      info_[static_cast<std::size_t>(it)] = info;
      last_.relaxed = last_.relaxed || info.relaxed;
      ++iterationsDone_;
      if (last_.status != RtiStatus::Ok) break;
    }
    const int ns = ocp_.slacks();
    for (const VecX& uk : rti_.controls())
      if (ns) last_.maxSlack = std::max(last_.maxSlack, uk.tail(ns).maxCoeff());
    last_.softened = last_.maxSlack > kSlackTol;
    relaxedSamples_ += last_.relaxed ? 1 : 0;
    softenedSamples_ += last_.softened ? 1 : 0;
    u_ = rti_.controls()[0].head(nu);
    return last_;
  }

  /// The input to apply (nu entries, the slacks stripped).
  const VecX& input() const { return u_; }
  /// The plan: per interval [u; slacks].
  const std::vector<VecX>& controls() const { return rti_.controls(); }
  const Ocp& ocp() const { return ocp_; }
  const CeSample& lastSample() const { return last_; }
  /// Samples since initialise() that needed the relaxed QP / left an active slack.
  int relaxedSamples() const { return relaxedSamples_; }
  int softenedSamples() const { return softenedSamples_; }
  int iterationsDone() const { return iterationsDone_; }
  const RtiInfo& iterationInfo(int i) const { return info_[static_cast<std::size_t>(i)]; }

 private:
  Ocp ocp_;
  RtiSolver<Ocp> rti_;
  int iterations_;
  bool shift_;
  bool first_ = true;
  bool prepared_ = false;  // prepare() ran for the coming sample
  RtiStatus prepStatus_ = RtiStatus::NotPrepared;
  int iterationsDone_ = 0;
  int relaxedSamples_ = 0, softenedSamples_ = 0;
  CeSample last_;
  std::array<RtiInfo, kMaxIterations> info_{};
  VecX u_;
};

}  // namespace tubempc
