// Certainty-equivalent MPC in the same harness: per sample, `iterations` real-time
// iterations from the newest measurement; the first control is applied with a zero-order
// hold. A failed RTI applies the previous plan's next control (the solver keeps its shifted
// controls on failure), never a control held past the interval it was planned for.
#pragma once
#include <array>
#include <vector>

#include "tubempc/core/timer.hpp"
#include "tubempc/ocp/ce_ocp.hpp"
#include "tubempc/rti/rti_solver.hpp"

namespace tubempc {

template <InputAffineModel M>
class CeController {
 public:
  using Ocp = CeOcp<M>;
  static constexpr int kMaxIterations = 16;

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
    const std::vector<VecX> u(ocp_.dims().N, ocp_.settings().uref);
    if (!rti_.setControls(x0, u) || rti_.sqp(x0, sqpIterations) != RtiStatus::Ok)
      throw InvalidInput("ce controller: the certainty-equivalent OCP fails from x0");
    first_ = true;
    u_ = rti_.controls()[0];
  }

  /// One sample from measurement x. Returns false on failure; input() is then the first
  /// control of the shifted previous plan.
  bool update(const VecX& x) {
    iterationsDone_ = 0;
    if (shift_ && !first_) rti_.shift();
    first_ = false;
    RtiStatus st = RtiStatus::Ok;
    for (int it = 0; it < iterations_; ++it) {
      st = rti_.prepare();
      if (st == RtiStatus::Ok) st = rti_.feedback(x);
      info_[static_cast<std::size_t>(it)] = rti_.info();
      ++iterationsDone_;
      if (st != RtiStatus::Ok) break;
    }
    u_ = rti_.controls()[0];
    return st == RtiStatus::Ok;
  }

  const VecX& input() const { return u_; }
  const std::vector<VecX>& controls() const { return rti_.controls(); }
  int iterationsDone() const { return iterationsDone_; }
  const RtiInfo& iterationInfo(int i) const { return info_[static_cast<std::size_t>(i)]; }

 private:
  Ocp ocp_;
  RtiSolver<Ocp> rti_;
  int iterations_;
  bool shift_;
  bool first_ = true;
  int iterationsDone_ = 0;
  std::array<RtiInfo, kMaxIterations> info_{};
  VecX u_;
};

}  // namespace tubempc
