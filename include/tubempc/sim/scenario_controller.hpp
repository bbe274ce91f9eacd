// One controller of a configured scenario behind an interface that names no model: the
// certainty-equivalent or the tube controller, built and started from x0 exactly as `tubempc
// run` builds them (sim/scenario_runner.hpp), stepped by the caller. The Python bindings'
// controllers (docs/python.md) are these.
//
// The tube controller keeps two tubes like the closed loop (sim/closed_loop.hpp): the active
// one, whose boundary feedback law input() evaluates, and the one the last update() published,
// which takes over at its start time (t + tube.delay) if it holds the state then.
//
// For scripting and bindings: the calls take and return VecX and may allocate. The real-time
// path is the controllers themselves with a PublishedTube (docs/realtime.md).
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "tubempc/rti/rti_options.hpp"
#include "tubempc/scenario/scenario.hpp"

namespace tubempc {

/// A tube on its grid: every sample of the horizon and the backup tail, in time order (an
/// interval's two ends are both kept, so u_x jumps between equal times).
struct TubeGrid {
  std::vector<double> t;
  MatXX q;               ///< samples x nx
  MatXX ux;              ///< samples x nu: the centre input
  std::vector<MatXX> Q;  ///< the shape at each sample
  double tailStart = 0;  ///< where the backup tail begins (t.back() when there is none)
  bool endless = false;  ///< the invariant set follows t.back()
};

class ScenarioController {
 public:
  virtual ~ScenarioController() = default;
  virtual bool isTube() const = 0;
  virtual int nx() const = 0;
  virtual int nu() const = 0;
  /// The preparation phase of the next sample (needs no measurement); optional.
  virtual RtiStatus prepare() = 0;
  /// One MPC sample from measurement x at time t. Returns what happened: the RTI status name
  /// (CE) or the tube update's ("published", "rti failed", ...).
  virtual std::string update(double t, const VecX& x) = 0;
  /// The status of the last sample's RTI.
  virtual RtiStatus rtiStatus() const = 0;
  /// The input at (t, x). CE: the last sample's first control. Tube: the active tube's law
  /// mu(t, x); a published tube whose start has come takes over first if x lies in it.
  virtual VecX input(double t, const VecX& x) = 0;
  /// Tube only (empty otherwise): the active tube, or the last published one.
  virtual TubeGrid tube(bool published) const = 0;
  /// Tube only (empty otherwise): the centre and shape at t of the active tube, or the last
  /// published one, interpolated as the law interpolates them.
  virtual void tubeAt(double t, bool published, VecX& q, MatXX& Q) const = 0;
};

}  // namespace tubempc
