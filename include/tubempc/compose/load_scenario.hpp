// Reading, checking and writing scenario configurations (TOML, docs/config.md).
//
// Every error is a tubempc::InvalidInput whose message is "<source>: <dotted.key>: <problem>"
// (or "<source>: line L: <problem>" for TOML syntax errors), so that a user can find the
// offending line without reading code.
#pragma once
#include <string>
#include <string_view>

#include "tubempc/scenario/scenario.hpp"

namespace tubempc {

/// Parses a scenario from TOML text: starts from ScenarioConfig{} and overrides every key
/// present. Unknown keys and tables, wrong types and floats for integer keys are errors.
/// `source` names the text in messages (usually the file path). Ends with validateScenario.
ScenarioConfig parseScenario(std::string_view toml, const std::string& source);

/// Checks ranges and consistency (finite numbers, positive parameters, periods that are
/// multiples of the fine period, a start inside the state constraint, ...). Throws
/// InvalidInput naming `source` and the dotted TOML key of the first offending value.
void validateScenario(const ScenarioConfig& config, const std::string& source);

/// Reads the file at `path` and parses it (messages name `path`).
ScenarioConfig loadScenario(const std::string& path);

/// The embedded default scenario (examples/quadrotor.toml compiled into the library); equal
/// to ScenarioConfig{}.
ScenarioConfig defaultScenario();

/// Writes every key of `config` as TOML, such that parseScenario(toToml(c), ...) == c (floats
/// are written in shortest round-trip form).
std::string toToml(const ScenarioConfig& config);

}  // namespace tubempc
