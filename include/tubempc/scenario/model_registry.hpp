// The model seam (docs/models.md, "Adding a model"): every model is one folder models/<name>/
// whose register.cpp defines one ModelEntry. CMake collects the folders and generates the list
// (registeredModels); nothing else in the library, the CLI, the report or the figures names a
// particular model. A scenario's `model.name` picks the entry; the entry owns the [model]
// table's keys (its parameters), sizes the task vectors and builds and runs the controllers.
#pragma once
#include <any>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "tubempc/core/types.hpp"
#include "tubempc/scenario/key_table.hpp"

namespace tubempc {

struct ScenarioRunOptions;
struct ScenarioResult;
class ScenarioController;
struct InvariantReport;
struct LqrTubeCheck;
struct TubeCheckReport;
struct RealtimeOutcome;
struct RealtimeRun;
struct RtiBenchReport;
struct ValidationOptions;
struct ValidationReport;

/// A named quantity of the model (a state or an input) and its unit.
struct Quantity {
  std::string name, unit;
};

/// What outputs and the model-independent checks need to know about a configured model.
struct ModelInfo {
  std::string timeUnit = "s";
  std::vector<Quantity> states, inputs;
  MatXX C;  ///< state constraints C^T x <= c (nx x nc)
  VecX c;
  VecX uLo, uHi;  ///< the input box
  VecX qw;        ///< the disturbance set W = E(q_w, Q_w)
  MatXX Qw;
  std::array<int, 2> plotStates{};  ///< the 3-D figures show (t, x_a, x_b)
  /// The bounder's domain limits |q_j| + sqrt(Q_jj) <= l: two tube OCP rows each.
  int domainLimits = 0;
  /// The model is the paper's (its Table II figures are this model's reference).
  bool paperModel = false;
  /// "p_x <= 4": constraint row k in the states' names.
  std::string constraintText(int k) const;
};

/// One nonlinearity bounder Omega of a model (method section 2) and every command run with it; a
/// model lists one per bounder it has (compose/model_commands.hpp writes them from the model and
/// the bounder).
struct BounderEntry {
  /// The tube.bounder values it serves ("auto"; one bounder may have several forms).
  std::vector<std::string_view> names;
  /// The whole scenario (sim/scenario_run.hpp).
  ScenarioResult (*run)(const ScenarioConfig&, const ScenarioRunOptions&);
  /// `tubempc invariant`: the invariant set at task.xref, `grid` values of lambda and kappa per
  /// radius, `starts` boundary points simulated (sim/invariant_report.hpp).
  InvariantReport (*invariant)(const ScenarioConfig&, int grid, int starts);
  /// `tubempc tube-check`: the heuristic tube along a clipped LQR path from task.x0 to
  /// task.xref, checked by Monte Carlo (sim/lqr_tube_check.hpp).
  TubeCheckReport (*tubeCheck)(const ScenarioConfig&, const LqrTubeCheck&);
  /// `tubempc realtime`: both levels on two threads for `run.duration` wall-clock seconds with
  /// a simulated plant (sim/realtime_runner.hpp).
  RealtimeOutcome (*realtime)(const ScenarioConfig&, const RealtimeRun& run);
  /// `tubempc bench`: appends the closed-loop RTI timings of the configured controllers,
  /// `ceRtis` and `tubeRtis` RTIs (sim/rti_bench.hpp).
  void (*bench)(const ScenarioConfig&, int ceRtis, int tubeRtis, std::uint64_t seed,
                RtiBenchReport& out);
  /// A controller of the configured scenario, the tube one when `tube`, started from task.x0
  /// (sim/scenario_controller.hpp: the Python bindings' controllers).
  std::unique_ptr<ScenarioController> (*controller)(const ScenarioConfig&, bool tube);
  /// `tubempc validate`: appends our SQP against Ipopt on the configured OCPs
  /// (validate/ocp_validation.hpp).
  void (*validate)(const ScenarioConfig&, const ValidationOptions&, ValidationReport& out);
};

struct ModelEntry {
  std::string_view name;
  std::string_view summary;  ///< one line: what the model is
  int nx, nu, nw;
  /// The [model] table's keys after `name`: the model's parameters, bound with modelParam.
  std::vector<keys::Key> (*keys)();
  /// The model's default scenario: ScenarioConfig{} (which names no model) with the model's
  /// name, parameters and every model-sized vector (task, input weights, braking input, the
  /// set's radius scale) filled in, and the settings the model needs other than the struct's.
  ScenarioConfig (*defaults)();
  /// Names, units and the system data of the configured model; throws InvalidInput for
  /// parameters the model rejects.
  ModelInfo (*info)(const ScenarioConfig&);
  /// The checks that need the model itself (e.g. a hand-written bounder's domain); after the
  /// model-independent ones. Throws InvalidInput "<source>: <key>: <msg>".
  void (*check)(const ScenarioConfig&, const std::string& source);
  /// Its bounders, the automatic one ("auto") first: every model has it.
  std::vector<BounderEntry> bounders;
  /// Rows `tubempc bench` times before the configured ones and blocks `tubempc validate` checks
  /// before them, on settings of the model's own (the quadrotor: the paper's); null for none.
  void (*referenceBench)(int ceRtis, int tubeRtis, std::uint64_t seed,
                         RtiBenchReport& out) = nullptr;
  void (*referenceValidate)(const ValidationOptions&, ValidationReport& out) = nullptr;

  /// The bounder serving tube.bounder = `name`; throws InvalidInput "model <m> has the
  /// bounders \"auto\", ... (got \"<name>\")" (the scenario's checks add the key).
  const BounderEntry& bounder(std::string_view name) const;
};

/// Every registered model, in folder order (generated by CMake from models/*/register.cpp).
const std::vector<const ModelEntry*>& registeredModels();

/// The entry named `name`; throws InvalidInput "model.name: unknown model ... (available: ...)".
const ModelEntry& findModel(std::string_view name);

/// The model's parameters held by c.model (its defaults when nothing was set).
template <class P>
const P& modelParams(const ModelConfig& c) {
  if (const P* p = std::any_cast<P>(&c.params)) return *p;
  static const P defaults{};
  return defaults;
}

namespace keys {

/// Binds a [model] key to the member M of the model's parameter struct, held in
/// ScenarioConfig::model.params (a std::any, so that the config names no model).
template <class T>
struct MemberOf;
template <class P, class T>
struct MemberOf<T P::*> {
  using Params = P;
};

template <auto M>
inline constexpr Binding modelParam{[](ScenarioConfig& c) -> Field {
                                      using P = typename MemberOf<decltype(M)>::Params;
                                      if (!std::any_cast<P>(&c.model.params)) c.model.params = P{};
                                      return &(std::any_cast<P&>(c.model.params).*M);
                                    },
                                    [](const ScenarioConfig& c) -> ConstField {
                                      using P = typename MemberOf<decltype(M)>::Params;
                                      return &(modelParams<P>(c.model).*M);
                                    }};

}  // namespace keys

}  // namespace tubempc
