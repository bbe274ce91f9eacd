// The real-time mode of a scenario (`tubempc realtime`, docs/realtime.md): the tube controller's
// two levels on two threads in wall-clock time with a simulated plant, for any registered model
// (its entry's `realtime`, scenario/model_registry.hpp; the body is sim/realtime_runner.hpp).
#pragma once
#include <array>

#include "tubempc/control/realtime_loop.hpp"
#include "tubempc/sim/closed_loop.hpp"

namespace tubempc {

/// What `tubempc realtime` asks for besides the scenario.
struct RealtimeRun {
  double duration = 2.0;         ///< wall-clock seconds
  SchedulingRequest scheduling;  ///< the threads' scheduling (core/rt_scheduling.hpp)
};

struct RealtimeOutcome {
  RealtimeOptions options;         ///< periods, duration and latency bound used
  RealtimeReport loop;             ///< the two loops' timing and hand-over counts
  RunResult plant;                 ///< the fast loop's checks, as in the simulated closed loop
  int notPublished = 0;            ///< samples whose update did not publish a tube
  int withoutActive = 0;           ///< samples whose hand-over set knew only the input box
  std::array<int, 5> byOutcome{};  ///< updates by TubeUpdate
  std::array<int, 6> byCause{};    ///< certification failures by CertifyStatus
  /// A tube exit, a constraint violation or an input outside the box happened.
  bool guaranteeBroken() const {
    return plant.tubeExits > 0 || plant.violated() || plant.inputViolations > 0;
  }
  /// The low level held an input longer than it covers.
  bool holdFault() const { return loop.holdFaults > 0; }
  /// Tubes ran out, or the high level never published one: a collapse even where the plant
  /// stayed safe (on a start tube that ends in the invariant set, for instance).
  bool collapsed() const {
    return plant.expiredSteps > 0 || (loop.mpcUpdates > 0 && loop.published == 0);
  }
  bool failed() const { return guaranteeBroken() || holdFault() || collapsed(); }
};

}  // namespace tubempc
