// The scenario keys as data: the key tables of docs/config.md, generated from the key
// definitions (src/scenario/config_keys.cpp, one entry per key), and the checks that keep the docs
// and examples/quadrotor.toml in step with them (tests/config/config_docs_test.cpp).
#pragma once
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "tubempc/scenario/scenario.hpp"

namespace tubempc {

/// The key tables of docs/config.md: the TOML tables of the model-independent keys in file order,
/// "" (the top level), "model" (only `name`), ..., "tube.braking", "sim"; then the [model] table
/// of each registered model, "model: <name>" (scenario/model_registry.hpp).
std::vector<std::string> configTables();

/// Every key of a scenario for `model`, dotted ("scenario", "model.d0", "tube.braking.points"),
/// in file order.
std::vector<std::string> configKeyNames(std::string_view model = kDefaultModel);

/// The markdown table of one TOML table's keys (key | type | default | unit | meaning | valid
/// range), defaults from ScenarioConfig{} (a model's table: from its default scenario). Throws
/// std::out_of_range for an unknown table.
std::string configKeyTable(std::string_view table);

/// Every key table, each between its markers `<!-- keys:begin [model] -->` and
/// `<!-- keys:end -->` ("[top level]" for ""): the generated text of docs/config.md. Markers
/// count only at the start of a line.
std::string configKeyTables();

/// `markdown` with the text between each pair of markers replaced by the generated table; a
/// registered model without markers gets a section with them after the last model's table.
std::string withConfigKeyTables(std::string_view markdown);

/// Where the marked tables of `markdown` disagree with the key definitions: one line per table
/// that is missing, duplicated, unknown or different (naming its first differing line). Empty
/// when every table is exactly the generated text.
std::vector<std::string> configKeyTableMismatches(std::string_view markdown);

/// The keys marked as a run's settings (`summary` in their definition), table by table as
/// {"ce": {"N": 6, ...}, "tube": {..., "braking": {"enabled": true}}, "sim": {...}}: the
/// settings block of summary.json. Choices are their names, arrays arrays, and non-finite
/// floats the strings "inf", "-inf", "nan".
nlohmann::json summarySettings(const ScenarioConfig& c);

/// The dotted keys whose values differ between a and b (exact comparison), in file order.
std::vector<std::string> differingKeys(const ScenarioConfig& a, const ScenarioConfig& b);

/// The dotted keys that the TOML text does not spell out (they would take their default).
/// Throws InvalidInput "<source>: line L: ..." for a syntax error.
std::vector<std::string> keysMissingFrom(std::string_view toml, const std::string& source);

}  // namespace tubempc
