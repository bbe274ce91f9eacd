// THE list of scenario keys (docs/config.md, "How keys are defined"). One entry per key: the
// TOML name, the ScenarioConfig member it binds to (the member's type is the key's type, its
// initialiser in include/tubempc/scenario/scenario.hpp the default), the valid range that the
// parser checks, the unit and the doc of the "meaning" column. `also` names the constraints
// that involve other keys, checked by explicit code in validateScenario.
//
// The parser, the range checks, unknown-key detection, toToml and the key tables of
// docs/config.md come from this list; tests/config/config_docs_test.cpp fails when the docs or
// examples/quadrotor.toml disagree with it.
#include <cmath>

#include "tubempc/scenario/key_table.hpp"
#include "tubempc/scenario/resource_limits.hpp"

namespace tubempc::keys {

namespace {

using S = ScenarioConfig;
constexpr Eigen::Index nx = kNx, nu = kNu;
constexpr double kMaxState = 1e6;  // bound on |state entries| and |wall| (m, m/s, rad)

std::vector<Table> makeDefinitions() {
  const Range state = within(-kMaxState, kMaxState).as("[-1e6, 1e6]");
  const Range iterations =
      between(1, limits::kMaxIterations).because(" (the controller's fixed workspace)");
  const std::string maxPerInterval = std::to_string(limits::kMaxPerInterval);
  return {
      {"",
       {
           {.name = "scenario",
            .field = at<&S::scenario>,
            .range = plainName(),
            .doc = "name; results go to `results/<scenario>/`"},
       }},
      {"model",
       {
           {.name = "name",
            .field = at<&S::model, &ModelConfig::name>,
            .range = plainName(),
            .doc = "the registered model (docs/models.md); its parameters are the table's "
                   "other keys, listed per model below",
            .also = "a registered model (its folder under `models/`)"},
       }},
      {"task",
       {
           {.name = "x0",
            .field = at<&S::task, &TaskConfig::x0>,
            .entries = nx,
            .range = state,
            .unit = "the model's",
            .doc = "initial state",
            .also = "inside the model's state constraints `C^T x0 <= c`, and the model's own "
                    "checks (docs/models.md; the quadrotor: angles `abs(x0[6]), abs(x0[7]) < "
                    "π/2`, with `tube.enabled` `abs(x0[j]) + sqrt(tube.eps) <= 1.3` for "
                    "`j = 6, 7`, the bounder's domain)"},
           {.name = "xref",
            .field = at<&S::task, &TaskConfig::xref>,
            .entries = nx,
            .range = state,
            .unit = "same",
            .doc = "target state. With terminal ingredients it is also their linearisation "
                   "point.",
            .also = "inside `C^T xref <= c`; with `tube.terminal_lqr` or "
                    "`tube.braking.enabled` an equilibrium: `f(xref, q_w) + G u_ref = 0` for "
                    "some `u_ref` (the quadrotor: `xref[3..9] = 0`, the hover input)"},
           {.name = "P",
            .field = at<&S::task, &TaskConfig::Pdiag>,
            .entries = nx,
            .range = ge(0),
            .doc = "diagonal of the state weight, used by both controllers and by the terminal "
                   "LQR"},
       }},
      {"ce",
       {
           {.name = "enabled",
            .field = at<&S::ce, &CeConfig::enabled>,
            .doc = "run this controller",
            .also = "`ce.enabled` or `tube.enabled` must be true"},
           {.name = "N",
            .field = at<&S::ce, &CeConfig::loop, &LoopConfig::N>,
            .range = between(1, limits::kMaxN),
            .doc = "shooting intervals (horizon `N dt`)",
            .also = ">= `tube.N`",
            .summary = true},
           {.name = "steps",
            .field = at<&S::ce, &CeConfig::loop, &LoopConfig::steps>,
            .range = between(1, limits::kMaxSteps),
            .doc = "RK4 steps per interval",
            .summary = true},
           {.name = "dt",
            .field = at<&S::ce, &CeConfig::loop, &LoopConfig::dt>,
            .range = gt(0),
            .unit = "time unit",
            .doc = "interval length",
            .summary = true},
           {.name = "R",
            .field = at<&S::ce, &CeConfig::loop, &LoopConfig::Rdiag>,
            .entries = nu,
            .range = ge(0),
            .doc = "diagonal of the weight on `u - u_ref` (the equilibrium input at `xref`)"},
           {.name = "period",
            .field = at<&S::ce, &CeConfig::loop, &LoopConfig::period>,
            .range = gt(0),
            .unit = "time unit",
            .doc = "MPC period",
            .also = "an integer multiple of `sim.fine_period`; <= `sim.duration`",
            .summary = true},
           {.name = "delay",
            .field = at<&S::ce, &CeConfig::loop, &LoopConfig::delay>,
            .range = ge(0),
            .unit = "time unit",
            .doc = "modelled computation delay: the new input is applied this long after the "
                   "measurement",
            .also = "< `ce.period`; an integer multiple of `sim.fine_period`",
            .summary = true},
           {.name = "iterations",
            .field = at<&S::ce, &CeConfig::loop, &LoopConfig::iterations>,
            .range = iterations,
            .doc = "SQP iterations per sample (1 = real-time iteration)",
            .summary = true},
           {.name = "shift",
            .field = at<&S::ce, &CeConfig::loop, &LoopConfig::shift>,
            .doc = "shift the previous solution before each sample"},
           {.name = "soft_weight",
            .field = at<&S::ce, &CeConfig::softWeight>,
            .range = ge(0).because(" (0 or inf: hard)").orInfinite(),
            .unit = "1/(constraint unit × time unit)",
            .doc = "weight `w` of the exact L1 penalty of the soft state constraints: cost "
                   "`w int s dt` for an excess `s` of the wall. Where the hard problem is "
                   "feasible and `w` exceeds its multipliers the solution is the hard one; past "
                   "the wall the QP stays feasible. Small: cuts into the wall to track; large: "
                   "brakes and returns at saturated inputs, and with this horizon overshoots "
                   "(docs/run.md, \"The certainty-equivalent baseline\")",
            .also = "with `0` or `inf` an infeasible QP is solved relaxed",
            .summary = true},
           {.name = "terminal_lqr",
            .field = at<&S::ce, &CeConfig::terminalLqr>,
            .doc = "terminal cost: the hover LQR cost-to-go of tube MPC (weights "
                   "`tube.lqr_state_weight`, `tube.lqr_input_weight`); not in the paper, and "
                   "with it CE does not cross the wall in the default scenario",
            .also = "needs `(task.xref, hover input)` to be an equilibrium (see Errors)",
            .summary = true},
       }},
      {"tube",
       {
           {.name = "enabled",
            .field = at<&S::tube, &TubeConfig::enabled>,
            .doc = "run this controller",
            .also = "see `ce.enabled`"},
           {.name = "N",
            .field = at<&S::tube, &TubeConfig::loop, &LoopConfig::N>,
            .range = between(1, limits::kMaxN),
            .doc = "shooting intervals (horizon `N dt`)",
            .also = "<= `ce.N` (the first guess takes the first `tube.N` controls of the `[ce]` "
                    "solution)",
            .summary = true},
           {.name = "steps",
            .field = at<&S::tube, &TubeConfig::loop, &LoopConfig::steps>,
            .range = between(1, limits::kMaxSteps),
            .doc = "RK4 steps per interval (the paper: 3). Measured: with 3 steps (h = 67 ms) "
                   "the coarse RK4 of the Q equation lets Q lose definiteness in the rollout "
                   "after about 4.4 s of the default scenario, every later step is rejected "
                   "and the controller loses the plant; with 6 it holds",
            .summary = true},
           {.name = "dt",
            .field = at<&S::tube, &TubeConfig::loop, &LoopConfig::dt>,
            .range = gt(0),
            .unit = "time unit",
            .doc = "interval length",
            .also = "an integer multiple of `tube.certify_step`",
            .summary = true},
           {.name = "R",
            .field = at<&S::tube, &TubeConfig::loop, &LoopConfig::Rdiag>,
            .entries = nu,
            .range = ge(0),
            .doc = "diagonal of the weight on `u_x - u_ref`"},
           {.name = "period",
            .field = at<&S::tube, &TubeConfig::loop, &LoopConfig::period>,
            .range = gt(0),
            .unit = "time unit",
            .doc = "MPC period",
            .also = "an integer multiple of `sim.fine_period`; <= `sim.duration`",
            .summary = true},
           {.name = "delay",
            .field = at<&S::tube, &TubeConfig::loop, &LoopConfig::delay>,
            .range = ge(0),
            .unit = "time unit",
            .doc = "computation delay: a tube is planned for, and handed over at, this long "
                   "after the measurement, from an initial set that holds the state there "
                   "(`docs/handover.md`); in `tubempc realtime` the latency bound (must be > 0 "
                   "there). 0.02 is 2.5 times the largest latency measured on this machine "
                   "(`docs/realtime.md`)",
            .also = "< `tube.period`; an integer multiple of `sim.fine_period`",
            .summary = true},
           {.name = "iterations",
            .field = at<&S::tube, &TubeConfig::loop, &LoopConfig::iterations>,
            .range = iterations,
            .doc = "SQP iterations per sample (the paper: 1)",
            .summary = true},
           {.name = "shift",
            .field = at<&S::tube, &TubeConfig::loop, &LoopConfig::shift>,
            .doc = "shift the previous solution before each sample"},
           {.name = "bounder",
            .field = at<&S::tube, &TubeConfig::bounder>,
            .doc = "the nonlinearity bounder `Omega`. `\"auto\"`: the automatic bounder of "
                   "any model ([bounder.md](bounder.md)). The quadrotor's Lemma 1: "
                   "`\"trace\"`: smallest trace, `\"volume\"`: smallest volume, "
                   "`\"printed\"`: the paper's printed form, which is not a valid bounder "
                   "([method section 6](method.md#6-the-quadrotor-example)) and is kept only "
                   "for comparison.",
            .also = "one the model has: `\"auto\"` for every model",
            .summary = true},
           {.name = "eps",
            .field = at<&S::tube, &TubeConfig::eps>,
            .range = gt(0),
            .unit = "state units²",
            .doc = "initial tube `Q(0) = eps I` around the measured state",
            .also = "the model's own checks (see `task.x0`)"},
           {.name = "w_lambda_kappa",
            .field = at<&S::tube, &TubeConfig::wLambdaKappa>,
            .range = ge(0),
            .doc = "weight pulling `lambda` and `kappa` toward their reference values"},
           {.name = "w_K",
            .field = at<&S::tube, &TubeConfig::wK>,
            .range = ge(0),
            .doc = "weight pulling the gains `K` toward their reference"},
           {.name = "lambda_min",
            .field = at<&S::tube, &TubeConfig::lambdaMin>,
            .range = gt(0),
            .unit = "time unit",
            .doc = "lower bound on `lambda`",
            .also = "<= `tube.lambda_max`"},
           {.name = "lambda_max",
            .field = at<&S::tube, &TubeConfig::lambdaMax>,
            .range = finite(),
            .unit = "time unit",
            .doc = "upper bound on `lambda`"},
           {.name = "kappa_min",
            .field = at<&S::tube, &TubeConfig::kappaMin>,
            .range = gt(0),
            .unit = "time unit",
            .doc = "lower bound on `kappa`",
            .also = "<= `tube.kappa_max`"},
           {.name = "kappa_max",
            .field = at<&S::tube, &TubeConfig::kappaMax>,
            .range = finite(),
            .unit = "time unit",
            .doc = "upper bound on `kappa`"},
           {.name = "K_max",
            .field = at<&S::tube, &TubeConfig::Kmax>,
            .range = gt(0),
            .doc = "bound on every gain entry: `abs(K_ij) <= K_max`"},
           {.name = "terminal_lqr",
            .field = at<&S::tube, &TubeConfig::terminalLqr>,
            .doc = "terminal cost: the hover LQR cost-to-go of the centre, "
                   "`(q(T) - x_ref)^T P_T (q(T) - x_ref)` "
                   "([method 8.4](method.md#84-the-papers-horizon-cannot-stop-in-time))",
            .also = "needs an equilibrium `xref`",
            .summary = true},
           {.name = "lqr_state_weight",
            .field = at<&S::tube, &TubeConfig::lqrStateWeight>,
            .range = gt(0),
            .doc = "LQR state weight `diag(P) + this I`",
            .also = "checked even when `terminal_lqr = false`"},
           {.name = "lqr_input_weight",
            .field = at<&S::tube, &TubeConfig::lqrInputWeight>,
            .range = gt(0),
            .doc = "LQR input weight `this I` (not `tube.R`)",
            .also = "checked even when `terminal_lqr = false`"},
           {.name = "certify_step",
            .field = at<&S::tube, &TubeConfig::certifyStep>,
            .range = gt(0),
            .unit = "time unit",
            .doc = "step of the grid on which the tube is re-integrated, certified and "
                   "published (`dt / certify_step` steps per interval)",
            .also = "must divide `tube.dt`; `tube.dt / certify_step` <= " + maxPerInterval},
           {.name = "K_step",
            .field = at<&S::tube, &TubeConfig::Kstep>,
            .range = ge(0),
            .doc = "trust region on the gains: an entry of K changes by at most this per RTI "
                   "step (0: no limit). Measured on the default scenario: without it the first "
                   "RTI steps in K break (7) at the first node (`sqrt(K_i Q K_i^T)` is poorly "
                   "linearised for large gain steps) and certification fails from the second "
                   "sample on"},
           {.name = "input_backoff",
            .field = at<&S::tube, &TubeConfig::inputBackoff>,
            .range = ge(0).lt(0.5),
            .unit = "fraction of the half-range",
            .doc = "(7) is kept `input_backoff (hi_i - lo_i) / 2` inside each input bound at "
                   "the OCP nodes"},
           {.name = "state_backoff",
            .field = at<&S::tube, &TubeConfig::stateBackoff>,
            .range = ge(0),
            .unit = "constraint units",
            .doc = "(10) is kept this far inside each state constraint at the OCP nodes"},
           {.name = "handover",
            .field = at<&S::tube, &TubeConfig::handover>,
            .doc = "the initial set at the hand-over instant: `\"fuse\"` (intersection of the "
                   "two below), `\"enclose\"` (the motion over the delay), `\"inherit\"` (the "
                   "active tube's cross-section); `docs/handover.md`",
            .summary = true},
           {.name = "mode",
            .field = at<&S::tube, &TubeConfig::mode>,
            .doc = "`\"full\"`: the tube OCP (65 states, 35 controls for the quadrotor) at "
                   "every sample; `\"zero_order\"`: the gains `(lambda, kappa, K)` of the "
                   "start tube kept, `Q` propagated along the last centre path, and only the "
                   "centre problem (the size of the certainty-equivalent one) solved with "
                   "constraints tightened by that `Q`; certified like the full mode "
                   "([method 10](method.md#10-the-zero-order-tube-mode))",
            .also = "`\"zero_order\"` needs `terminal_set` `\"none\"` or `\"backup\"`; "
                    "`tubempc run --controller tube-zo` sets it",
            .summary = true},
           {.name = "zero_order_multipliers",
            .field = at<&S::tube, &TubeConfig::zeroOrderMultipliers>,
            .doc = "the zero-order mode's `(lambda, kappa)` per interval: `\"heuristic\"`, those "
                   "of [method 4](method.md#4-the-initial-guess) at the interval's start on the "
                   "propagated tube; `\"fixed\"`, the start tube's, shifted with `K`",
            .also = "read only when `mode = \"zero_order\"`",
            .summary = true},
           {.name = "terminal_set",
            .field = at<&S::tube, &TubeConfig::terminalSet>,
            .doc = "the robust invariant set at `task.xref` (`tubempc invariant`, "
                   "`docs/invariant.md`): `\"backup\"` the low level's endless backup after "
                   "every tube that ends inside it; `\"soft\"` also a penalty on the excess of "
                   "`E(q(T), Q(T))` over it in the tube OCP, `\"hard\"` a terminal "
                   "constraint; `\"none\"` not computed",
            .summary = true},
           {.name = "terminal_set_size",
            .field = at<&S::tube, &TubeConfig::terminalSetSize>,
            .doc = "which invariant set: `\"smallest\"` trace, or `\"largest\"` scaled "
                   "copy of the smallest (the one tubes can reach; `docs/invariant.md`)",
            .summary = true},
           {.name = "terminal_set_radius",
            .field = at<&S::tube, &TubeConfig::terminalSetRadius>,
            .range = gt(0),
            .unit = "units of the states (times the scale)",
            .doc = "the invariant set's largest radius `D` on the components `Omega` depends "
                   "on: `Q(k, k) <= (D scale_k)^2`, for `D` in this times 0.1, 0.25, 0.5, 1",
            .summary = true},
           {.name = "terminal_set_radius_scale",
            .field = at<&S::tube, &TubeConfig::terminalSetRadiusScale>,
            .entries = kNx,
            .range = gt(0),
            .doc = "per-state factor of that radius (states of different units, or near the "
                   "bounder's domain: the quadruple tank's levels)"},
           {.name = "terminal_set_weight",
            .field = at<&S::tube, &TubeConfig::terminalSetWeight>,
            .range = gt(0),
            .doc = "weight of the soft terminal containment (`w max(0, g - 1)^2`, g <= 1 "
                   "inside)",
            .summary = true},
       }},
      {"tube.braking",
       {
           {.name = "enabled",
            .field = at<&S::tube, &TubeConfig::braking, &BrakingConfig::enabled>,
            .doc = "impose the tail",
            .also = "needs an equilibrium `xref`",
            .summary = true},
           {.name = "input",
            .field = at<&S::tube, &TubeConfig::braking, &BrakingConfig::input>,
            .entries = nu,
            .range = finite(),
            .unit = "the model's",
            .doc = "the constant backup input (the quadrotor: `0.6 lo1 = -0.6 π/9` pitch, no "
                   "roll, hover thrust `g / kT`). These are fixed numbers: they do not follow "
                   "changes of the model's parameters.",
            .also = "inside the input box `U` (checked even when disabled)"},
           {.name = "horizon",
            .field = at<&S::tube, &TubeConfig::braking, &BrakingConfig::horizon>,
            .range = gt(0).le(limits::kMaxHorizon),
            .unit = "time unit",
            .doc = "tail length"},
           {.name = "points",
            .field = at<&S::tube, &TubeConfig::braking, &BrakingConfig::points>,
            .range = between(1, limits::kMaxPoints),
            .doc = "constraint instants, evenly spaced in `(0, horizon]`"},
           {.name = "margin",
            .field = at<&S::tube, &TubeConfig::braking, &BrakingConfig::margin>,
            .range = ge(0),
            .unit = "constraint units",
            .doc = "extra distance to each state constraint (`C^T x <= c - margin`)"},
       }},
      {"sim",
       {
           {.name = "duration",
            .field = at<&S::sim, &SimConfig::duration>,
            .range = gt(0),
            .unit = "time unit",
            .doc = "simulated time per run",
            .also = ">= `ce.period` and >= `tube.period` (both, whether enabled or not); "
                    "`duration / fine_period` <= " +
                    std::to_string(static_cast<long long>(limits::kMaxFineSteps)) + " fine steps"},
           {.name = "fine_period",
            .field = at<&S::sim, &SimConfig::finePeriod>,
            .range = gt(0),
            .unit = "time unit",
            .doc = "low-level period: plant RK4 step, evaluation of the feedback law `mu`, "
                   "hold of input and disturbance",
            .summary = true},
           {.name = "disturbance",
            .field = at<&S::sim, &SimConfig::disturbance>,
            .doc =
                "`\"uniform\"`: uniform in `W`, piecewise constant. `\"boundary\"`: uniform "
                "on the boundary of `W`, piecewise constant. `\"adversarial\"`: on the "
                "boundary, chosen at every fine step; for tube MPC it pushes `x` away from "
                "the tube centre, for CE MPC it pushes along the constraint normals. `\"none\"`: "
                "`w = q_w`. The nominal run is always `\"none\"`.",
            .summary = true},
           {.name = "disturbance_hold",
            .field = at<&S::sim, &SimConfig::disturbanceHold>,
            .range = finite(),
            .unit = "time unit",
            .doc = "a new random disturbance every this many seconds",
            .also = ">= `sim.fine_period` (need not be a multiple of it)",
            .summary = true},
           {.name = "disturbance_scale",
            .field = at<&S::sim, &SimConfig::disturbanceScale>,
            .range = ge(0),
            .doc = "`w = q_w + scale (w' - q_w)` with `w'` from `W`. 1 stays in `W`; > 1 "
                   "leaves it (beyond the tube's guarantee).",
            .summary = true},
           {.name = "runs",
            .field = at<&S::sim, &SimConfig::runs>,
            .range = between(1, limits::kMaxRuns),
            .doc = "disturbed Monte Carlo runs per controller, plus one nominal run",
            .also = "within the memory limit (see Errors)"},
           {.name = "seed",
            .field = at<&S::sim, &SimConfig::seed>,
            .doc = "random seed. Disturbed run `r` (from 0) uses `seed + r + 1`, the same for "
                   "both controllers."},
           {.name = "max_hold",
            .field = at<&S::sim, &SimConfig::maxHold>,
            .range = gt(0),
            .unit = "time unit",
            .doc = "the longest interval between two evaluations of `mu` that the tube's "
                   "guarantee is taken to cover ([realtime.md](realtime.md#the-low-levels-rate)); "
                   "`tubempc realtime` counts every longer fast period as a hold fault",
            .also = ">= `sim.fine_period`"},
           {.name = "exit_tol",
            .field = at<&S::sim, &SimConfig::exitTol>,
            .range = ge(0),
            .doc = "a fine step counts as a tube exit when "
                   "`(x - q)^T Q^-1 (x - q) > 1 + exit_tol`"},
           {.name = "freeze_from",
            .field = at<&S::sim, &SimConfig::freezeFrom>,
            .range = ge(0),
            .unit = "time unit",
            .doc = "fault injection: tube MPC's high level publishes nothing from this instant "
                   "for `freeze_for` seconds, in every run (a stalled MPC thread); the plant runs "
                   "on the last tube, its backup tail and, where that tube ends inside it, the "
                   "invariant set ([handover.md](handover.md), [invariant.md](invariant.md))"},
           {.name = "freeze_for",
            .field = at<&S::sim, &SimConfig::freezeFor>,
            .range = ge(0),
            .unit = "time unit",
            .doc = "length of that stall; 0: none"},
       }},
  };
}

}  // namespace

const std::vector<Table>& commonDefinitions() {
  static const std::vector<Table> d = checkedDefinitions(makeDefinitions());
  return d;
}

}  // namespace tubempc::keys
