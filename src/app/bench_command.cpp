// `tubempc bench`: per-RTI latency of certainty-equivalent and tube MPC for the quadrotor in a
// closed loop (the paper's Table II split), median / p99 / max over many RTIs.
#include <iomanip>
#include <nlohmann/json.hpp>
#include <random>

#include "tubempc/app/commands.hpp"
#include "tubempc/app/rti_samples.hpp"
#include "tubempc/control/tube_init.hpp"
#include "tubempc/core/stats.hpp"
#include "tubempc/model/quadrotor_bounder.hpp"
#include "tubempc/ocp/quadrotor_settings.hpp"
#include "tubempc/sim/disturbance.hpp"
#include "tubempc/sim/plant.hpp"

namespace tubempc::app {

namespace {
using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;

// Closed loop: every period, one RTI from the measured state, the plant integrated over the
// period with the first control and a piecewise-constant disturbance uniform in W, then shift.
template <class Ocp, class ApplyFn>
void closedLoop(RtiSolver<Ocp>& rti, const Quadrotor& m, const VecX& x0, int rtis, double period,
                std::uint64_t seed, const ApplyFn& firstInput, RtiSamples& out) {
  const auto& sys = m.system();
  PiecewiseDisturbance<3> dist(sys.W, DisturbanceKind::Uniform, 0.01, seed);
  Vec<10> x = x0;
  const int sub = 100;
  double t = 0;
  for (int r = 0; r < rtis; ++r) {
    const RtiStatus ps = rti.prepare();
    if (ps == RtiStatus::Ok) rti.feedback(VecX(x));
    out.add(rti.info());
    const Vec<3> u = firstInput(rti);
    const double h = period / sub;
    for (int s = 0; s < sub; ++s, t += h) {
      const Vec<3> w = dist.at(t);
      plantStep(m, x, u, w, h);
    }
    rti.shift();
  }
}
}  // namespace

int runBench(const BenchArgs& a, std::ostream& out) {
  if (a.ceRtis < 1 || a.tubeRtis < 1)
    throw InvalidInput("bench: --ce-rtis and --tube-rtis must be >= 1");
  const Quadrotor m;
  const QuadrotorTask task;
  RtiSamples ce, tube;
  {
    const CeOcp<Quadrotor> ocp(m, quadrotorCeSettings(m, task));
    RtiSolver<CeOcp<Quadrotor>> rti(ocp);
    rti.setControls(task.x0, std::vector<VecX>(6, VecX(m.hoverInput())));
    closedLoop(
        rti, m, task.x0, a.ceRtis, 0.2, a.seed,
        [](const auto& r) { return Vec<3>(r.controls()[0]); }, ce);
  }
  {
    const QuadrotorBounder b(m);
    TubeOcp<Dyn> ocp(Dyn(m, b), quadrotorTubeSettings(m, task));
    RtiOptions opt;
    opt.rolloutNodes = true;
    opt.meritLineSearch = true;
    const auto uc = ceCentreInputs(CeOcp<Quadrotor>(m, quadrotorCeSettings(m, task)), task.x0, 3);
    const auto init = initialiseTube(ocp, task.x0, uc, opt, 30);
    if (init.status != TubeInitStatus::Ok) throw InvalidInput("bench: tube initialisation failed");
    RtiSolver<TubeOcp<Dyn>> rti(ocp, opt);
    rti.setControls(task.x0, init.reduced);
    closedLoop(
        rti, m, task.x0, a.tubeRtis, 0.2, a.seed + 1,
        [](const auto& r) { return Vec<3>(r.controls()[0].template segment<3>(2)); }, tube);
  }
  nlohmann::json j{{"ce", ce.json()}, {"tube", tube.json()}};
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
    for (const char* c : {"ce", "tube"}) {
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
