// `tubempc bench`: per-RTI latency of certainty-equivalent and tube MPC for the quadrotor in a
// closed loop (the paper's Table II split), median / p99 / max over many RTIs, with the
// paper's settings (models/quadrotor/settings.hpp) and with the shipped ones (the default
// scenario, examples/quadrotor.toml: terminal ingredients, 6 RK4 steps, 2 RTIs per sample).
#include <iomanip>
#include <nlohmann/json.hpp>
#include <random>

#include "quadrotor/bounder.hpp"
#include "quadrotor/from_config.hpp"
#include "quadrotor/instances.hpp"  // the shared instances
#include "quadrotor/settings.hpp"
#include "tubempc/app/commands.hpp"
#include "tubempc/app/rti_samples.hpp"
#include "tubempc/config/load_scenario.hpp"
#include "tubempc/control/tube_init.hpp"
#include "tubempc/core/stats.hpp"
#include "tubempc/sim/disturbance.hpp"
#include "tubempc/sim/plant.hpp"

namespace tubempc::app {

namespace {
using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;

// How the loop runs: the MPC period, RTIs per sample, shift between samples.
struct Loop {
  double period = 0.2;
  int iterations = 1;
  bool shift = true;
};

// Closed loop: every period, `iterations` RTIs from the measured state, the plant integrated
// over the period with the first control and a piecewise-constant disturbance uniform in W,
// then shift.
template <class Ocp, class ApplyFn>
void closedLoop(RtiSolver<Ocp>& rti, const Quadrotor& m, const VecX& x0, int rtis, const Loop& loop,
                std::uint64_t seed, const ApplyFn& firstInput, RtiSamples& out) {
  const auto& sys = m.system();
  PiecewiseDisturbance<3> dist(sys.W, DisturbanceKind::Uniform, 0.01, seed);
  Vec<10> x = x0;
  const int sub = 100;
  double t = 0;
  for (int r = 0; r < rtis;) {
    for (int i = 0; i < loop.iterations && r < rtis; ++i, ++r) {
      const RtiStatus ps = rti.prepare();
      if (ps == RtiStatus::Ok) rti.feedback(VecX(x));
      out.add(rti.info());
    }
    const Vec<3> u = firstInput(rti);
    const double h = loop.period / sub;
    for (int s = 0; s < sub; ++s, t += h) {
      const Vec<3> w = dist.at(t);
      plantStep(m, x, u, w, h);
    }
    if (loop.shift) rti.shift();
  }
}

nlohmann::json settingsJson(const OcpDims& d, const Loop& loop) {
  return {{"N", d.N},
          {"steps", d.steps},
          {"iterations", loop.iterations},
          {"period", loop.period},
          {"terminal_residuals", d.nrT},
          {"terminal_constraints", d.nhT}};
}

// Certainty-equivalent MPC from hover.
nlohmann::json benchCe(const Quadrotor& m, const CeOcpSettings& s, const RtiOptions& opt,
                       const VecX& x0, int rtis, const Loop& loop, std::uint64_t seed) {
  const CeOcp<Quadrotor> ocp(m, s);
  RtiSolver<CeOcp<Quadrotor>> rti(ocp, opt);
  rti.setControls(x0, std::vector<VecX>(s.N, VecX(m.hoverInput())));
  RtiSamples out;
  closedLoop(
      rti, m, x0, rtis, loop, seed, [](const auto& r) { return Vec<3>(r.controls()[0]); }, out);
  nlohmann::json j = out.json();
  j["settings"] = settingsJson(ocp.dims(), loop);
  return j;
}

// Tube MPC from the reduced problem's solution (method section 4); the centre input is applied.
nlohmann::json benchTube(const Quadrotor& m, const QuadrotorBounder& b, const TubeOcpSettings& s,
                         const CeOcpSettings& ce, const RtiOptions& opt, const VecX& x0, int rtis,
                         const Loop& loop, std::uint64_t seed) {
  TubeOcp<Dyn> ocp(Dyn(m, b), s);
  const auto uc = ceCentreInputs(CeOcp<Quadrotor>(m, ce), x0, s.N);
  const auto init = initialiseTube(ocp, x0, uc, opt, 30);
  if (init.status != TubeInitStatus::Ok) throw InvalidInput("bench: tube initialisation failed");
  RtiSolver<TubeOcp<Dyn>> rti(ocp, opt);
  rti.setControls(x0, init.reduced);
  RtiSamples out;
  closedLoop(
      rti, m, x0, rtis, loop, seed,
      [](const auto& r) { return Vec<3>(r.controls()[0].template segment<3>(2)); }, out);
  nlohmann::json j = out.json();
  j["settings"] = settingsJson(ocp.dims(), loop);
  return j;
}
}  // namespace

int runBench(const BenchArgs& a, std::ostream& out) {
  if (a.ceRtis < 1 || a.tubeRtis < 1)
    throw InvalidInput("bench: --ce-rtis and --tube-rtis must be >= 1");
  nlohmann::json j;
  {  // The paper's settings (as before: one RTI per 0.2 s sample, no relaxed QP).
    const Quadrotor m;
    const QuadrotorTask task;
    const QuadrotorBounder b(m);
    const CeOcpSettings ce = quadrotorCeSettings(m, task);
    j["ce"] = benchCe(m, ce, RtiOptions{}, task.x0, a.ceRtis, Loop{}, a.seed);
    RtiOptions opt;
    opt.rolloutNodes = true;
    opt.meritLineSearch = true;
    j["tube"] = benchTube(m, b, quadrotorTubeSettings(m, task), ce, opt, task.x0, a.tubeRtis,
                          Loop{}, a.seed + 1);
  }
  {  // The shipped settings and RTI options of `tubempc run` (src/config).
    const ScenarioConfig cfg = defaultScenario();
    const Quadrotor m(quadrotorParams(cfg.model));
    const QuadrotorBounder b(m, QuadrotorBounder::parseForm(cfg.tube.bounder));
    const CeOcpSettings ce = ceSettings(cfg, m);
    auto loop = [](const LoopConfig& l) { return Loop{l.period, l.iterations, l.shift}; };
    j["ce_shipped"] =
        benchCe(m, ce, ceRtiOptions(), cfg.task.x0, a.ceRtis, loop(cfg.ce.loop), a.seed);
    j["tube_shipped"] = benchTube(m, b, tubeSettings(cfg, m), ce, tubeRtiOptions(), cfg.task.x0,
                                  a.tubeRtis, loop(cfg.tube.loop), a.seed + 1);
  }
  j["machine"] = {{"compiler", __VERSION__},
#ifdef __AVX2__
                  {"avx2", true},
#else
                  {"avx2", false},
#endif
                  {"threads", 1}};
  j["paper_us"] = {{"ce_rti", 159},
                   {"tube_rti", 81600},
                   {"acado_here_ce_rti", 19},
                   {"acado_here_tube_rti", 4900}};
  if (a.json) {
    out << j.dump() << "\n";
  } else {
    out << std::fixed << std::setprecision(1);
    for (const char* c : {"ce", "tube", "ce_shipped", "tube_shipped"}) {
      const auto& r = j[c];
      out << c << ": RTI median " << r["rti_us"]["median"].get<double>() << " us, p99 "
          << r["rti_us"]["p99"].get<double>() << ", max " << r["rti_us"]["max"].get<double>()
          << " over " << r["rtis"] << " RTIs (" << r["failed_rtis"] << " failed); feedback median "
          << r["feedback_us"]["median"].get<double>() << " us; integration "
          << r["phases_us"]["integration"].get<double>() << ", condensing "
          << r["phases_us"]["condensing"].get<double>() << ", QP "
          << r["phases_us"]["qp"].get<double>() << ", other "
          << r["phases_us"]["other"].get<double>() << "\n";
    }
  }
  return 0;
}

}  // namespace tubempc::app
