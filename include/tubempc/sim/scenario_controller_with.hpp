// makeController (sim/scenario_controller.hpp) for a model and its bounder: the body every
// model's entry instantiates. Builds and starts each controller as runScenarioWith does
// (sim/scenario_runner.hpp), so that a stepped controller reproduces `tubempc run`'s first
// samples bit for bit.
#pragma once
#include <cmath>
#include <memory>
#include <string>

#include "tubempc/scenario/controller_settings.hpp"
#include "tubempc/sim/scenario_controller.hpp"

namespace tubempc {

namespace scenario_detail {

// A measurement of nx entries; `who` names the controller in the message.
inline void checkState(const VecX& x, int nx, const char* who) {
  if (x.size() != nx)
    throw InvalidInput(std::string(who) + ": x needs " + std::to_string(nx) + " entries (got " +
                       std::to_string(x.size()) + ")");
}

template <InputAffineModel M>
class CeHandle final : public ScenarioController {
 public:
  CeHandle(const M& m, const ScenarioConfig& cfg)
      : ocp_(m, ceControllerSettings(cfg, m)),
        ctrl_(ocp_, ceRtiOptions(), cfg.ce.loop.iterations, cfg.ce.loop.shift) {
    ctrl_.initialise(cfg.task.x0);
  }
  bool isTube() const override { return false; }
  int nx() const override { return M::nx; }
  int nu() const override { return M::nu; }
  RtiStatus prepare() override { return ctrl_.prepare(); }
  std::string update(double, const VecX& x) override {
    checkState(x, M::nx, "ce controller");
    return to_string(ctrl_.update(x).status);
  }
  RtiStatus rtiStatus() const override { return ctrl_.lastSample().status; }
  VecX input(double, const VecX&) override { return ctrl_.input(); }
  TubeGrid tube(bool) const override { return {}; }
  void tubeAt(double, bool, VecX& q, MatXX& Q) const override {
    q.resize(0);
    Q.resize(0, 0);
  }

 private:
  CeOcp<M> ocp_;
  CeController<M> ctrl_;
};

template <InputAffineModel M, class Bounder>
class TubeHandle final : public ScenarioController {
  using Dyn = TubeDynamics<M, Bounder>;
  static constexpr int kNx = M::nx, kNu = M::nu;

 public:
  TubeHandle(const M& m, const Bounder& b, const ScenarioConfig& cfg)
      : ocp_(Dyn(m, b), tubeSettings(cfg, m, b)),
        ctrl_(ocp_, tubeRtiOptions(), tubeControllerOptions(cfg)),
        // The closed loop's delay, on its fine grid.
        delay_(static_cast<double>(std::lround(cfg.tube.loop.delay / cfg.sim.finePeriod)) *
               cfg.sim.finePeriod) {
    // As runScenarioWith: one controller initialises, the stepped one starts from its result.
    const CeOcp<M> ce(m, ceSettings(cfg, m));
    TubeController<Dyn> init(ocp_, tubeRtiOptions(), tubeControllerOptions(cfg));
    active_ = init.makeBuffer();
    ctrl_.start(
        init.initialise(cfg.task.x0, ceCentreInputs(ce, cfg.task.x0, cfg.tube.loop.N), &active_));
    back_ = active_;
  }
  bool isTube() const override { return true; }
  int nx() const override { return kNx; }
  int nu() const override { return kNu; }
  RtiStatus prepare() override { return ctrl_.prepare(); }
  std::string update(double t, const VecX& x) override {
    checkState(x, kNx, "tube controller");
    const TubeUpdate up = ctrl_.update(t, x, {delay_, &active_}, back_);
    pending_ = up == TubeUpdate::Published;
    return to_string(up);
  }
  RtiStatus rtiStatus() const override { return ctrl_.rtiStatus(); }
  VecX input(double t, const VecX& x) override {
    checkState(x, kNx, "tube controller");
    const Vec<kNx> xs(x);
    Vec<kNx> g;
    // The hand-over of the closed loop: at its start the published tube takes over if it
    // holds the state (a state outside it keeps the active tube, whose law is still valid).
    if (pending_ && t >= back_.t0() - 1e-12) {
      pending_ = false;
      if (back_.ratio(t, xs, g) <= 1.0) std::swap(active_, back_);
    }
    Vec<kNu> u;
    active_.feedback(t, xs, u, scratch_);
    return u;
  }
  TubeGrid tube(bool published) const override {
    const PublishedTube<kNx, kNu>& p = published ? back_ : active_;
    TubeGrid g;
    g.tailStart = p.tailStart();
    g.endless = p.endless();
    int rows = 0;
    for (int k = 0; k < p.intervals(); ++k) rows += p.perInterval(k) + 1;
    g.q.resize(rows, kNx);
    g.ux.resize(rows, kNu);
    int r = 0;
    for (int k = 0; k < p.intervals(); ++k)
      for (int j = 0; j <= p.perInterval(k); ++j, ++r) {
        g.t.push_back(p.t0() + p.dt() * k + p.dt() * j / p.perInterval(k));
        g.q.row(r) = p.sample(k, j).q.transpose();
        g.ux.row(r) = p.sample(k, j).ux.transpose();
        g.Q.emplace_back(p.shape(k, j));
      }
    return g;
  }
  void tubeAt(double t, bool published, VecX& q, MatXX& Q) const override {
    Vec<kNx> qs;
    Mat<kNx, kNx> Qs;
    (published ? back_ : active_).tubeAt(t, qs, Qs);
    q = qs;
    Q = Qs;
  }

 private:
  TubeOcp<Dyn> ocp_;
  TubeController<Dyn> ctrl_;
  double delay_;
  PublishedTube<kNx, kNu> active_, back_;
  bool pending_ = false;
  typename PublishedTube<kNx, kNu>::Sample scratch_;
};

}  // namespace scenario_detail

/// makeController for a model and its bounder; a model's entry calls it.
template <InputAffineModel M, class Bounder>
std::unique_ptr<ScenarioController> makeControllerWith(const M& m, const Bounder& b,
                                                       const ScenarioConfig& cfg, bool tube) {
  if (tube) return std::make_unique<scenario_detail::TubeHandle<M, Bounder>>(m, b, cfg);
  return std::make_unique<scenario_detail::CeHandle<M>>(m, cfg);
}

}  // namespace tubempc
