// The closed-loop RTI benchmark of `tubempc bench` for any model (docs/performance.md): the
// certainty-equivalent and the tube RTI run in a loop with a simulated plant, every RTI's
// timings recorded. Each period runs the loop's RTIs from the measured state, integrates the
// plant over the period with the first control and a piecewise-constant disturbance uniform in
// W, then shifts. Set-up code: allocates; the RTIs themselves do not.
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "tubempc/control/tube_controller.hpp"
#include "tubempc/control/tube_init.hpp"
#include "tubempc/core/error.hpp"
#include "tubempc/scenario/controller_settings.hpp"
#include "tubempc/sim/disturbance.hpp"
#include "tubempc/sim/plant.hpp"

namespace tubempc {

/// How the benchmark's loop runs: the MPC period, RTIs per sample, shift between samples.
struct BenchLoop {
  double period = 0.2;
  int iterations = 1;
  bool shift = true;
  /// The paper's rows: their OCP becomes infeasible during the flight (method section 8.4), so
  /// a failed RTI ends the flight untimed, and the next flight starts from x0 under a new
  /// disturbance seed. The row then times the RTIs of the OCP where it has a solution.
  bool restartOnFailure = false;
};

/// One row of the benchmark: every RTI's info, with the OCP's sizes and the loop.
struct RtiBenchRow {
  std::string name;
  std::vector<RtiInfo> infos;
  OcpDims dims;
  BenchLoop loop;
  int flights = 0;         ///< flights from x0 the row's RTIs come from
  int infeasibleEnds = 0;  ///< flights ended by a failed RTI (restartOnFailure), not timed
};

/// The rows of `tubempc bench` for one model, in print order.
struct RtiBenchReport {
  std::string model;
  std::vector<RtiBenchRow> rows;
  /// Published figures to compare with (the quadrotor's: the paper's and ACADO's), in us.
  std::vector<std::pair<std::string, double>> referenceUs;
};

// The plant side of every row: each period `sample(t, x, infos)` runs one MPC sample from the
// measured state x (appending its RTIs' infos) and returns the input to apply, or nothing to
// end the row; the plant is integrated over the period under a piecewise-constant disturbance
// uniform in W. The row is cut to `rtis` RTIs.
template <InputAffineModel M, class Sample>
void benchLoop(const M& m, const VecX& x0, int rtis, const BenchLoop& loop, std::uint64_t seed,
               const Sample& sample, std::vector<RtiInfo>& out) {
  PiecewiseDisturbance<M::nw> dist(m.system().W, DisturbanceKind::Uniform, 0.01, seed);
  Vec<M::nx> x = x0;
  const int sub = 100;
  const double h = loop.period / sub;
  double t = 0;
  while (static_cast<int>(out.size()) < rtis) {
    const std::optional<Vec<M::nu>> u = sample(t, x, out);
    if (!u) break;
    for (int s = 0; s < sub; ++s, t += h) plantStep(m, x, *u, dist.at(t), h);
  }
  if (static_cast<int>(out.size()) > rtis) out.resize(static_cast<std::size_t>(rtis));
}

// Flights of a bare RTI solver from x0 until the row holds `rtis` RTIs. Each flight starts a
// new solver (no warm start or trust region carried over) by `start(rti)`; each sample runs the
// loop's RTIs from the measured state, applies the first control's input part, then shifts. Without
// restartOnFailure there is one flight, and failed RTIs are timed like the others. A flight whose
// first RTI fails ends the row short (the caller sees fewer RTIs) instead of restarting forever.
template <InputAffineModel M, class Ocp, class Start, class FirstInput>
void benchFlights(const Ocp& ocp, const RtiOptions& opt, const M& m, const VecX& x0, int rtis,
                  std::uint64_t seed, const Start& start, const FirstInput& firstInput,
                  RtiBenchRow& row) {
  const BenchLoop& loop = row.loop;
  while (static_cast<int>(row.infos.size()) < rtis) {
    RtiSolver<Ocp> rti(ocp, opt);
    start(rti);
    const std::size_t before = row.infos.size();
    bool failed = false;
    benchLoop(
        m, x0, rtis, loop, seed + static_cast<std::uint64_t>(1000 * row.flights),
        [&](double, const Vec<M::nx>& x, std::vector<RtiInfo>& infos) {
          for (int i = 0; i < loop.iterations && static_cast<int>(infos.size()) < rtis; ++i) {
            if (rti.prepare() == RtiStatus::Ok) rti.feedback(VecX(x));
            failed = loop.restartOnFailure && rti.info().status != RtiStatus::Ok;
            if (failed) return std::optional<Vec<M::nu>>();
            infos.push_back(rti.info());
          }
          const Vec<M::nu> u = firstInput(rti);
          if (loop.shift) rti.shift();
          return std::optional<Vec<M::nu>>(u);
        },
        row.infos);
    ++row.flights;
    if (!failed) break;
    ++row.infeasibleEnds;
    if (row.infos.size() == before) break;
  }
}

/// Certainty-equivalent MPC from x0, started at the settings' reference input.
template <InputAffineModel M>
RtiBenchRow benchCe(std::string name, const M& m, const CeOcpSettings& s, const RtiOptions& opt,
                    const VecX& x0, int rtis, const BenchLoop& loop, std::uint64_t seed) {
  const CeOcp<M> ocp(m, s);
  const std::vector<VecX> start(static_cast<std::size_t>(s.N), s.uref);
  RtiBenchRow row{std::move(name), {}, ocp.dims(), loop};
  benchFlights(
      ocp, opt, m, x0, rtis, seed, [&](auto& r) { r.setControls(x0, start); },
      [](const auto& r) { return Vec<M::nu>(r.controls()[0]); }, row);
  return row;
}

/// Tube MPC from the reduced problem's solution (method section 4); the centre input applied.
template <InputAffineModel M, class Bounder>
RtiBenchRow benchTube(std::string name, const M& m, const Bounder& b, const TubeOcpSettings& s,
                      const CeOcpSettings& ce, const RtiOptions& opt, const VecX& x0, int rtis,
                      const BenchLoop& loop, std::uint64_t seed) {
  using Dyn = TubeDynamics<M, Bounder>;
  TubeOcp<Dyn> ocp(Dyn(m, b), s);
  const auto uc = ceCentreInputs(CeOcp<M>(m, ce), x0, s.N);
  const auto init = initialiseTube(ocp, x0, uc, opt, 30);
  if (init.status != TubeInitStatus::Ok) throw InvalidInput("bench: tube initialisation failed");
  RtiBenchRow row{std::move(name), {}, ocp.dims(), loop};
  benchFlights(
      ocp, opt, m, x0, rtis, seed, [&](auto& r) { r.setControls(x0, init.reduced); },
      [](const auto& r) { return Vec<M::nu>(r.controls()[0].template segment<M::nu>(2)); }, row);
  return row;
}

/// Tube MPC as `tubempc run` drives it: the controller (control/tube_controller.hpp) started by
/// initialise() (its references, the reduced problem), each sample's RTIs from the measured
/// state with the initial shape eps I and the retry of rejected steps; the figures are the
/// RTIs', certification is not in them. The centre input is applied.
template <InputAffineModel M, class Bounder>
RtiBenchRow benchTubeController(std::string name, const ScenarioConfig& cfg, const M& m,
                                const Bounder& b, const CeOcpSettings& ce, int rtis,
                                const BenchLoop& loop, std::uint64_t seed) {
  using Dyn = TubeDynamics<M, Bounder>;
  const TubeOcp<Dyn> ocp(Dyn(m, b), tubeSettings(cfg, m, b));
  TubeController<Dyn> c(ocp, tubeRtiOptions(), tubeControllerOptions(cfg));
  const VecX x0 = cfg.task.x0;
  c.initialise(x0, ceCentreInputs(CeOcp<M>(m, ce), x0, ocp.dims().N));
  PublishedTube<M::nx, M::nu> out = c.makeBuffer();
  RtiBenchRow row{std::move(name), {}, ocp.dims(), loop, 1};
  // A sample without RTIs (a measurement the controller refuses) ends the row early rather
  // than looping: the row then holds fewer RTIs than asked, which the caller sees.
  benchLoop(
      m, x0, rtis, loop, seed,
      [&](double t, const Vec<M::nx>& x, std::vector<RtiInfo>& infos) {
        c.update(t, VecX(x), out);
        for (int i = 0; i < c.iterationsDone(); ++i) infos.push_back(c.iterationInfo(i));
        if (c.iterationsDone() == 0) return std::optional<Vec<M::nu>>();
        return std::optional<Vec<M::nu>>(c.firstCentreInput());
      },
      row.infos);
  return row;
}

/// The shipped rows of a configured model: the settings and RTI options of `tubempc run`, and
/// the zero-order mode of the same settings ("tube_zero_order").
template <InputAffineModel M, class Bounder>
void benchShipped(const ScenarioConfig& cfg, const M& m, const Bounder& b, int ceRtis, int tubeRtis,
                  std::uint64_t seed, RtiBenchReport& out) {
  const CeOcpSettings ce = ceSettings(cfg, m);
  auto loop = [](const LoopConfig& l) { return BenchLoop{l.period, l.iterations, l.shift}; };
  out.model = cfg.model.name;
  out.rows.push_back(
      benchCe("ce_shipped", m, ce, ceRtiOptions(), cfg.task.x0, ceRtis, loop(cfg.ce.loop), seed));
  out.rows.push_back(
      benchTubeController("tube_shipped", cfg, m, b, ce, tubeRtis, loop(cfg.tube.loop), seed + 1));
  // The zero-order mode of the same scenario (method section 10), where its terminal set allows.
  ScenarioConfig zo = cfg;
  zo.tube.mode = TubeMode::ZeroOrder;
  if (!ZeroOrderOcp<TubeDynamics<M, Bounder>>::unsupported(tubeSettings(zo, m, b)))
    out.rows.push_back(benchTubeController("tube_zero_order", zo, m, b, ce, tubeRtis,
                                           loop(zo.tube.loop), seed + 1));
}

}  // namespace tubempc
