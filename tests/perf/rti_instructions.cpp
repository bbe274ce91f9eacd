// Instruction counts of the real-time iterations, for the regression guard of
// tests/perf/instruction_budget.py (docs/performance.md, "Instruction budgets"). Run under
//   valgrind --tool=callgrind --instr-atstart=no
// it instruments only the measured RTIs: `rtis` certainty-equivalent and tube RTIs (prepare +
// feedback, the shift between them) of the default scenario's shipped settings, in a loop from
// x0 after one warm-up RTI, and dumps the counts of each block under the names "ce" and
// "tube"; then `rtis` certifications (control/tube_certify.hpp, with the backup tail) of the
// tube controller's first sample as `tubempc run` computes it, dumped as "certify". Set-up
// (the start SQPs, the heuristic tube, the controller's first sample) runs uninstrumented.
// Outside valgrind the client requests do nothing and it runs the same computations.
#include <valgrind/callgrind.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "quadrotor/bounder.hpp"
#include "support/quadrotor_config.hpp"
#include "support/quadrotor_instances.hpp"  // the shared instances
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/control/tube_controller.hpp"
#include "tubempc/control/tube_init.hpp"
#include "tubempc/rti/rti_solver.hpp"

using namespace tubempc;

namespace {

// `n` RTIs from x with the shift between them, instrumented and dumped as `name`; false when
// one of them fails (the count would then be of a different computation).
template <class Ocp>
bool measure(RtiSolver<Ocp>& rti, const VecX& x, int n, const char* name) {
  bool ok = rti.prepare() == RtiStatus::Ok && rti.feedback(x) == RtiStatus::Ok;  // warm-up
  rti.shift();
  CALLGRIND_START_INSTRUMENTATION;
  CALLGRIND_ZERO_STATS;
  for (int i = 0; i < n; ++i) {
    ok = ok && rti.prepare() == RtiStatus::Ok && rti.feedback(x) == RtiStatus::Ok;
    rti.shift();
  }
  CALLGRIND_DUMP_STATS_AT(name);
  CALLGRIND_STOP_INSTRUMENTATION;
  return ok;
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 0;
  if (n < 1) {
    std::fprintf(stderr, "usage: tubempc_rti_instructions RTIS (>= 1)\n");
    return 2;
  }
  const ScenarioConfig cfg = defaultScenario();
  const Quadrotor m(quadrotorParams(cfg.model));
  const VecX x0 = cfg.task.x0;
  const CeOcp<Quadrotor> ce(m, ceControllerSettings(cfg, m));  // what `tubempc run` runs
  RtiSolver<CeOcp<Quadrotor>> ceRti(ce, ceRtiOptions());
  ceRti.setControls(x0,
                    std::vector<VecX>(static_cast<std::size_t>(ce.dims().N), ce.settings().uref));
  const bool ceOk = measure(ceRti, x0, n, "ce");

  using Dyn = TubeDynamics<Quadrotor, QuadrotorBounder>;
  TubeOcp<Dyn> tube(Dyn(m, QuadrotorBounder(m)), tubeSettings(cfg, m));
  const auto uc = ceCentreInputs(CeOcp<Quadrotor>(m, ceSettings(cfg, m)), x0, tube.dims().N);
  const auto init = initialiseTube(tube, x0, uc, tubeRtiOptions(), 30);
  if (init.status != TubeInitStatus::Ok) {
    std::fprintf(stderr, "rti_instructions: the tube start failed\n");
    return 1;
  }
  RtiSolver<TubeOcp<Dyn>> tubeRti(tube, tubeRtiOptions());
  tubeRti.setControls(x0, init.reduced);
  const bool tubeOk = measure(tubeRti, x0, n, "tube");

  // The controller's certification of one sample: its first update from x0, then the same
  // certification of that sample's controls from x0 (initial shape eps I, as update() without
  // a delay), once as a warm-up and `n` times counted.
  TubeController<Dyn> ctrl(tube, tubeRtiOptions(), tubeControllerOptions(cfg));
  ctrl.initialise(x0, uc);
  PublishedTube<Dyn::nx, Dyn::nu> buf = ctrl.makeBuffer();
  bool certOk = ctrl.update(0.0, x0, buf) == TubeUpdate::Published;
  const std::vector<VecX> controls = ctrl.solver().controls();
  certOk = certOk && ctrl.certify(0.0, x0, controls, buf).status == CertifyStatus::Ok;
  CALLGRIND_START_INSTRUMENTATION;
  CALLGRIND_ZERO_STATS;
  for (int i = 0; i < n; ++i)
    certOk = certOk && ctrl.certify(0.0, x0, controls, buf).status == CertifyStatus::Ok;
  CALLGRIND_DUMP_STATS_AT("certify");
  CALLGRIND_STOP_INSTRUMENTATION;
  std::printf("rti_instructions: %d RTIs and certifications each; ce %s, tube %s, certify %s\n", n,
              ceOk ? "ok" : "FAILED", tubeOk ? "ok" : "FAILED", certOk ? "ok" : "FAILED");
  return ceOk && tubeOk && certOk ? 0 : 1;
}
