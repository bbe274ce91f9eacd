// A closed-loop scenario: the model and its parameters, the task, both controllers' settings,
// the disturbance and the Monte Carlo run. The struct names no model: the arrays sized by one
// (the task, the input weights, the braking input, the set's radius scale) start empty, and the
// model name empty. A scenario starts from its model's defaults (ModelEntry::defaults, which
// sets those and whatever else the model needs), so the initialisers below are the defaults
// of the settings a model leaves alone.
//
// Each member below is one TOML key, defined (name, range, unit, doc) by its entry in
// src/scenario/config_keys.cpp, which binds to the member. A member without an entry is not
// read, checked or written.
#pragma once
#include <any>
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>

#include "tubempc/core/types.hpp"

namespace tubempc {

/// The model of the embedded default scenario (examples/quadrotor.toml): the one a scenario
/// without `[model] name` runs.
inline constexpr const char* kDefaultModel = "quadrotor";

/// The model: its registered name (scenario/model_registry.hpp) and its parameters, which the
/// model's entry defines as the [model] table's other keys (held type-erased so that the
/// config names no model; read them with modelParams<P>).
struct ModelConfig {
  std::string name;
  std::any params;
};

/// The task: start, target, state weight (each sized by the model: nx entries).
struct TaskConfig {
  VecX x0, xref, Pdiag;
};

/// The keys whose value is one of a few names (`tube.terminal_set = "backup"`) are held as
/// enums; choiceNames(E{}) lists the names in the enum's order, and the key table reads and
/// writes them (scenario/key_table.hpp).
enum class TubeHandover : std::uint8_t { Fuse, Enclose, Inherit };
enum class TubeMode : std::uint8_t { Full, ZeroOrder };
enum class ZeroOrderMultipliers : std::uint8_t { Heuristic, Fixed };
enum class TerminalSetUse : std::uint8_t { None, Backup, Soft, Hard };
enum class TerminalSetSize : std::uint8_t { Largest, Smallest };
enum class SimDisturbance : std::uint8_t { Uniform, Boundary, Adversarial, None };

namespace choices {
inline constexpr std::array<std::string_view, 3> kHandover{"fuse", "enclose", "inherit"};
inline constexpr std::array<std::string_view, 2> kMode{"full", "zero_order"};
inline constexpr std::array<std::string_view, 2> kMultipliers{"heuristic", "fixed"};
inline constexpr std::array<std::string_view, 4> kTerminalSet{"none", "backup", "soft", "hard"};
inline constexpr std::array<std::string_view, 2> kSetSize{"largest", "smallest"};
inline constexpr std::array<std::string_view, 4> kDisturbance{"uniform", "boundary", "adversarial",
                                                              "none"};
}  // namespace choices

constexpr std::span<const std::string_view> choiceNames(TubeHandover) { return choices::kHandover; }
constexpr std::span<const std::string_view> choiceNames(TubeMode) { return choices::kMode; }
constexpr std::span<const std::string_view> choiceNames(ZeroOrderMultipliers) {
  return choices::kMultipliers;
}
constexpr std::span<const std::string_view> choiceNames(TerminalSetUse) {
  return choices::kTerminalSet;
}
constexpr std::span<const std::string_view> choiceNames(TerminalSetSize) {
  return choices::kSetSize;
}
constexpr std::span<const std::string_view> choiceNames(SimDisturbance) {
  return choices::kDisturbance;
}

/// The name of a choice as the scenario file writes it: choiceName(TerminalSetUse::Backup) is
/// "backup".
template <class E>
requires std::is_enum_v<E>
constexpr std::string_view choiceName(E e) { return choiceNames(e)[static_cast<std::size_t>(e)]; }

/// Settings common to both controllers' OCPs and their place in the loop.
/// Every model sets N, steps, dt and Rdiag in its defaults() (setDiscretisation); the
/// initialisers only keep a bare LoopConfig valid.
struct LoopConfig {
  int N = 3;            ///< shooting intervals
  int steps = 3;        ///< RK4 steps per interval
  double dt = 0.2;      ///< interval length [time unit]
  VecX Rdiag;           ///< input weight on u - u_ref (nu entries)
  double period = 0.2;  ///< MPC period [time unit] (a multiple of the fine period)
  double delay = 0.0;   ///< modelled computation delay [time unit] (< period)
  int iterations = 1;   ///< SQP iterations per sample (1 = RTI)
  bool shift = true;    ///< shift the previous solution before each sample
};

struct CeConfig {
  bool enabled = true;
  LoopConfig loop;
  /// Exact L1 penalty weight of the soft state constraints [per constraint unit of excess and time
  /// unit]; 0 or inf: hard constraints (the relaxed QP when infeasible). docs/run.md explains the
  /// trade.
  double softWeight = 10.0;
  /// Terminal cost: the hover LQR cost-to-go of tube MPC (tube.lqr_state_weight,
  /// tube.lqr_input_weight). Off: the paper's certainty-equivalent cost (positions and R).
  bool terminalLqr = false;
};

/// The backup tail of method 8.4: in the OCP in its linear form (from the terminal tube, apply
/// the constant input `input` to the model linearised at x_ref for `horizon` time units and keep
/// C^T x + sqrt(C^T Q(T) C) <= c - margin at `points` instants of the tail); every published
/// tube carries the tail itself, integrated and certified like the horizon
/// (docs/handover.md), horizon rounded up to whole intervals.
struct BrakingConfig {
  bool enabled = true;
  VecX input;            ///< the constant input of the tail (nu entries, inside U)
  double horizon = 3.0;  ///< [time unit]
  int points = 30;       ///< constraint instants, evenly spaced in (0, horizon]
  /// [constraint units] (smaller margins left some tubes' tails uncertifiable)
  double margin = 0.25;
};

struct TubeConfig {
  bool enabled = true;
  LoopConfig loop{.iterations = 2};
  std::string bounder = "auto";  ///< one the model has (docs/bounder.md)
  double eps = 1e-4;             ///< Q(0) = eps I
  double wLambdaKappa = 1e-4, wK = 1e-4;
  double lambdaMin = 0.1, lambdaMax = 100.0, kappaMin = 0.1, kappaMax = 1000.0, Kmax = 3.0;
  bool terminalLqr = true;       ///< terminal cost: the hover LQR cost-to-go of the centre
  double lqrStateWeight = 1e-3;  ///< LQR state weight diag(P) + this I
  double lqrInputWeight = 1e-2;  ///< LQR input weight this I
  BrakingConfig braking;
  double certifyStep = 1e-3;    ///< certification / publication grid [time unit] (divides dt)
  double Kstep = 0.02;          ///< a gain entry changes by at most this per RTI step
  double inputBackoff = 0.02;   ///< (7) kept this fraction of each half-range inside U
  double stateBackoff = 0.005;  ///< (10) kept this far inside X [constraint units]
  TubeHandover handover = TubeHandover::Fuse;  ///< initial set under a delay
  /// full: the tube OCP at every sample; zero_order: fixed gains, the centre problem with
  /// back-offs from the propagated Q (docs/method.md section 10).
  TubeMode mode = TubeMode::Full;
  /// zero_order: (lambda, kappa) per interval from the heuristics on the propagated tube
  /// (heuristic) or the start tube's (fixed).
  ZeroOrderMultipliers zeroOrderMultipliers = ZeroOrderMultipliers::Heuristic;
  /// The invariant set's use (none | backup | soft | hard). The quadrotor's tubes reach it from
  /// about 5 s on; its stored set (models/quadrotor/invariant_set.json) spares the SDP's seconds at
  /// every controller start (docs/invariant.md).
  TerminalSetUse terminalSet = TerminalSetUse::Backup;
  TerminalSetSize terminalSetSize = TerminalSetSize::Largest;  ///< which set
  /// The invariant set's radius bound: Q(k, k) <= (D scale_k)^2 on the components Omega
  /// depends on, for D in radius x {0.1, 0.25, 0.5, 1} (docs/invariant.md).
  double terminalSetRadius = 0.2;
  VecX terminalSetRadiusScale;     ///< nx entries
  double terminalSetWeight = 1e3;  ///< soft containment: w max(0, g - 1)^2
};

struct SimConfig {
  double duration = 6.0;      ///< simulated time [time unit]
  double finePeriod = 20e-6;  ///< low-level period [time unit]
  SimDisturbance disturbance = SimDisturbance::Uniform;
  double disturbanceHold = 0.01;  ///< a new disturbance every this long [time unit]
  double disturbanceScale = 1.0;  ///< w = q_w + scale (w' - q_w), w' in W (1: in W)
  int runs = 200;
  std::uint64_t seed = 1;
  double exitTol = 1e-3;  ///< a tube exit is (x-q)^T Q^-1 (x-q) > 1 + exitTol
  /// The longest hold of the low level's input the tube's guarantee is taken to cover [time unit]
  /// (docs/realtime.md, "The low level's rate"); a longer fast period is a hold fault.
  double maxHold = 1e-2;
  /// Fault injection: tube MPC's high level publishes nothing in [freezeFrom, freezeFrom +
  /// freezeFor) (a stalled MPC thread); 0: never.
  double freezeFrom = 0.0, freezeFor = 0.0;
};

struct ScenarioConfig {
  std::string scenario;  ///< name; results go to results/<scenario>/
  ModelConfig model;
  TaskConfig task;
  CeConfig ce;
  TubeConfig tube;
  SimConfig sim;
};

/// Both controllers' discretisation in a model's defaults(): N intervals of `steps` RK4 steps
/// of dt each, an MPC update every dt, and the input weight diag(Rdiag); the loops' other
/// settings stay.
struct Discretisation {
  int N;
  int steps;
  double dt;
  VecX Rdiag;
};
inline void setDiscretisation(ScenarioConfig& c, const Discretisation& d) {
  for (LoopConfig* l : {&c.ce.loop, &c.tube.loop}) {
    l->N = d.N;
    l->steps = d.steps;
    l->dt = d.dt;
    l->period = d.dt;
    l->Rdiag = d.Rdiag;
  }
}

}  // namespace tubempc
