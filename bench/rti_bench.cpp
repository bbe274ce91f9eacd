// One real-time iteration (prepare + feedback) of certainty-equivalent and tube MPC for the
// quadrotor from the paper's x0, and the feedback phase alone.
// Run: ./build/bench/tubempc_bench --benchmark_filter=Rti
#include <benchmark/benchmark.h>

#include <memory>

#include "quadrotor/bounder.hpp"
#include "quadrotor/settings.hpp"
#include "quadrotor/task.hpp"
#include "support/quadrotor_instances.hpp"  // the shared instances
#include "tubempc/control/tube_init.hpp"

using namespace tubempc;
using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;

namespace {
struct CeSetup {
  Quadrotor m;
  QuadrotorTask task;
  CeOcp<Quadrotor> ocp{m, quadrotorCeSettings(m)};
  RtiSolver<CeOcp<Quadrotor>> rti{ocp};
  CeSetup() {
    std::vector<VecX> u(6, VecX(m.hoverInput()));
    rti.setControls(task.x0, u);
    rti.sqp(task.x0, 50);
  }
};
struct TubeSetup {
  Quadrotor m;
  QuadrotorTask task;
  QuadrotorBounder b{m};
  TubeOcp<Dyn> ocp{Dyn(m, b), quadrotorTubeSettings(m)};
  RtiOptions opt;
  std::unique_ptr<RtiSolver<TubeOcp<Dyn>>> rti;
  TubeSetup() {
    opt.rolloutNodes = true;
    opt.meritLineSearch = true;
    const auto uc = ceCentreInputs(CeOcp<Quadrotor>(m, quadrotorCeSettings(m)), task.x0, 3);
    const auto init = initialiseTube(ocp, task.x0, uc, opt, 30);
    rti = std::make_unique<RtiSolver<TubeOcp<Dyn>>>(ocp, opt);
    rti->setControls(task.x0, init.reduced);
  }
};
void report(benchmark::State& st, const RtiInfo& i) {
  st.counters["integrate_us"] = i.tIntegrate;
  st.counters["condense_us"] = i.tCondense;
  st.counters["qp_us"] = i.tQp;
  st.counters["feedback_us"] = i.tFeedback;
}
}  // namespace

static void BM_RtiCe(benchmark::State& st) {
  CeSetup s;
  for (auto _ : st) {
    s.rti.prepare();
    s.rti.feedback(s.task.x0);
  }
  report(st, s.rti.info());
}
BENCHMARK(BM_RtiCe)->Unit(benchmark::kMicrosecond);

static void BM_RtiCeFeedbackOnly(benchmark::State& st) {
  CeSetup s;
  for (auto _ : st) {
    st.PauseTiming();
    s.rti.prepare();
    st.ResumeTiming();
    s.rti.feedback(s.task.x0);
  }
}
BENCHMARK(BM_RtiCeFeedbackOnly)->Unit(benchmark::kMicrosecond);

static void BM_RtiTube(benchmark::State& st) {
  TubeSetup s;
  for (auto _ : st) {
    s.rti->prepare();
    s.rti->feedback(s.task.x0);
  }
  report(st, s.rti->info());
}
BENCHMARK(BM_RtiTube)->Unit(benchmark::kMicrosecond);
