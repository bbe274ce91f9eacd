// The key definitions (src/scenario/config_keys.cpp) against what is derived from them or must
// agree with them: the key tables of docs/config.md, the models' scenario files
// (examples/quadrotor.toml, models/<name>/scenario.toml) and toToml.
//
// A model's defaults are written once, in its entry's defaults(); the docs' key tables and the
// values of the scenario files are generated from them (the files' comments are hand-written).
// To regenerate both after changing a key or a default:
//   TUBEMPC_UPDATE_DOCS=1 build/tests/test_config
//   --gtest_filter='ConfigDocs.KeyTablesAreTheGeneratedText:ModelScenarioFiles.*'
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/core/error.hpp"
#include "tubempc/scenario/config_keys.hpp"
#include "tubempc/scenario/model_registry.hpp"

namespace tubempc {
namespace {

const std::string kDocs = std::string(TUBEMPC_SOURCE_DIR) + "/docs/config.md";
const std::string kExample = std::string(TUBEMPC_SOURCE_DIR) + "/examples/quadrotor.toml";

using testing::readFile;

// The embedded default scenario's model's defaults (the quadrotor's).
ScenarioConfig defaults() { return findModel(kDefaultModel).defaults(); }

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + "\n";
  return s;
}

// The scenario file of `model`: the quadrotor's is the embedded default, examples/quadrotor.toml.
std::string scenarioFile(const std::string& model) {
  return model == kDefaultModel
             ? kExample
             : std::string(TUBEMPC_SOURCE_DIR) + "/models/" + model + "/scenario.toml";
}

// The value of every key of c as toToml writes it, by dotted name ("tube.braking.points").
std::map<std::string, std::string> tomlValues(const ScenarioConfig& c) {
  std::map<std::string, std::string> v;
  std::istringstream in(toToml(c));
  std::string line, table;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (line[0] == '[') {
      table = line.substr(1, line.find(']') - 1) + ".";
      continue;
    }
    const auto eq = line.find(" = ");
    if (eq != std::string::npos) v[table + line.substr(0, eq)] = line.substr(eq + 3);
  }
  return v;
}

// A scenario file with every `key = value` line's value replaced by c's, its comments kept
// (an inline comment stays in its column where the value leaves room). Keys the file has and
// c has not are left as they are (keysMissingFrom and loadScenario report them).
std::string withValuesOf(const std::string& text, const ScenarioConfig& c) {
  const std::map<std::string, std::string> values = tomlValues(c);
  std::istringstream in(text);
  std::ostringstream out;
  std::string line, table;
  while (std::getline(in, line)) {
    const auto start = line.find_first_not_of(' ');
    const auto eq = line.find('=');
    if (start != std::string::npos && line[start] == '[') {
      table = line.substr(start + 1, line.find(']') - start - 1) + ".";
    } else if (start != std::string::npos && line[start] != '#' && eq != std::string::npos) {
      std::string key = line.substr(start, eq - start);
      key.erase(key.find_last_not_of(' ') + 1);
      // An inline comment starts at a '#' outside a string.
      std::string::size_type hash = std::string::npos;
      bool quoted = false;
      for (auto i = eq; i < line.size() && hash == std::string::npos; ++i) {
        if (line[i] == '"') quoted = !quoted;
        if (line[i] == '#' && !quoted) hash = i;
      }
      if (const auto it = values.find(table + key); it != values.end()) {
        std::string lead = line.substr(0, start) + key + " = " + it->second;
        if (hash != std::string::npos) {
          const std::string comment = line.substr(hash);
          lead.append(lead.size() + 1 < hash ? hash - lead.size() : 2, ' ');
          lead += comment;
        }
        line = lead;
      }
    }
    out << line << "\n";
  }
  return out.str();
}

// `text` with the first occurrence of `from` replaced by `to` (which must occur).
std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "\"" << from << "\" not found";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(ConfigDocs, KeyTablesAreTheGeneratedText) {
  const std::string docs = readFile(kDocs);
  if (std::getenv("TUBEMPC_UPDATE_DOCS")) {
    std::ofstream(kDocs, std::ios::binary) << withConfigKeyTables(docs);
    GTEST_SKIP() << "rewrote the key tables of " << kDocs;
  }
  const std::vector<std::string> m = configKeyTableMismatches(docs);
  EXPECT_TRUE(m.empty()) << kDocs << " disagrees with the key definitions "
                         << "(src/scenario/config_keys.cpp); regenerate its tables with "
                         << "TUBEMPC_UPDATE_DOCS=1 (tests/config/config_docs_test.cpp):\n"
                         << join(m);
  EXPECT_EQ(withConfigKeyTables(docs), docs);
}

// The check above can fail: a default changed in a copy of the docs is reported, with the
// table and the line, and regenerating the copy restores the docs.
TEST(ConfigDocs, AChangedDefaultInTheDocsIsAMismatch) {
  const std::string docs = readFile(kDocs);
  const std::string row = "| `horizon` | float | 3.0 | time unit |";
  const std::string altered = replaced(docs, row, "| `horizon` | float | 4.0 | time unit |");
  const std::vector<std::string> m = configKeyTableMismatches(altered);
  ASSERT_EQ(m.size(), 1u) << join(m);
  EXPECT_EQ(m[0].rfind("[tube.braking]: line 5 of the key table differs", 0), 0u) << m[0];
  EXPECT_NE(m[0].find("docs:        | `horizon` | float | 4.0 |"), std::string::npos) << m[0];
  EXPECT_NE(m[0].find("definitions: | `horizon` | float | 3.0 |"), std::string::npos) << m[0];
  EXPECT_EQ(withConfigKeyTables(altered), docs);
}

TEST(ConfigDocs, MissingRowsMarkersAndUnknownTablesAreMismatches) {
  const std::string docs = readFile(kDocs);
  // A key's row deleted.
  const auto row = docs.find("| `exit_tol` |");
  ASSERT_NE(row, std::string::npos);
  std::string noRow = docs;
  noRow.erase(row, docs.find('\n', row) + 1 - row);
  std::vector<std::string> m = configKeyTableMismatches(noRow);
  ASSERT_EQ(m.size(), 1u) << join(m);
  EXPECT_EQ(m[0].rfind("[sim]: line ", 0), 0u) << m[0];
  // A table's markers removed.
  m = configKeyTableMismatches(replaced(docs, "<!-- keys:begin [model] -->", ""));
  ASSERT_EQ(m.size(), 1u) << join(m);
  EXPECT_EQ(m[0], "[model]: no `<!-- keys:begin [model] -->` marker");
  // A marker for a table that has no keys.
  m = configKeyTableMismatches(docs + "<!-- keys:begin [tube.brake] -->\n<!-- keys:end -->\n");
  ASSERT_EQ(m.size(), 1u) << join(m);
  EXPECT_EQ(m[0], "unknown table marker `<!-- keys:begin [tube.brake] -->`");
}

// A model registered since the docs were written (docs/tutorial.md, step 3) has no section:
// regenerating adds one with its markers and table after the last model's, and then the docs
// agree with the definitions.
TEST(ConfigDocs, RegeneratingAddsAMissingModelsSection) {
  const std::string docs = readFile(kDocs);
  const std::string begin = "<!-- keys:begin [model: pendulum] -->\n";
  const auto at = docs.find(begin);
  ASSERT_NE(at, std::string::npos);
  std::string without = docs;
  without.erase(at, docs.find("<!-- keys:end -->\n", at) + 18 - at);
  ASSERT_EQ(configKeyTableMismatches(without).size(), 1u);
  const std::string regenerated = withConfigKeyTables(without);
  EXPECT_TRUE(configKeyTableMismatches(regenerated).empty())
      << join(configKeyTableMismatches(regenerated));
  // Headed like the hand-written sections, with the placeholder the docs test rejects.
  const auto section = regenerated.find(
      "### The pendulum (`name = \"pendulum\"`)\n\nIts states, inputs and units, in a sentence.");
  ASSERT_NE(section, std::string::npos);
  EXPECT_LT(regenerated.find("<!-- keys:begin [model: quadtank] -->"), section);
  EXPECT_LT(section, regenerated.find("## `[task]`"));
}

TEST(ConfigDocs, GeneratedTablesHaveARowPerKey) {
  const std::string all = configKeyTables();
  for (const std::string& table : configTables()) {
    const std::string t = configKeyTable(table);
    EXPECT_NE(all.find(t), std::string::npos) << table;
  }
  std::set<std::string> seen;
  for (const std::string& key : configKeyNames()) {
    EXPECT_TRUE(seen.insert(key).second) << "defined twice: " << key;
    const std::string local = key.substr(key.rfind('.') + 1);
    std::string table = key.find('.') == std::string::npos ? "" : key.substr(0, key.rfind('.'));
    if (table == "model" && local != "name") table = "model: quadrotor";  // the model's own keys
    EXPECT_NE(configKeyTable(table).find("| `" + local + "` |"), std::string::npos) << key;
  }
  EXPECT_THROW(configKeyTable("simulation"), std::out_of_range);
}

// examples/quadrotor.toml spells out every key of the definitions with its default value.
TEST(ExampleFile, SpellsOutEveryKeyWithItsDefault) {
  const std::string text = readFile(kExample);
  EXPECT_TRUE(keysMissingFrom(text, kExample).empty()) << join(keysMissingFrom(text, kExample));
  const ScenarioConfig parsed = loadScenario(kExample);
  EXPECT_TRUE(differingKeys(parsed, defaults()).empty()) << join(differingKeys(parsed, defaults()));
  // The embedded copy is the same file.
  EXPECT_TRUE(differingKeys(defaultScenario(), defaults()).empty());
}

// Each registered model's scenario file (scenarioFile) spells out every key, and its values are
// the model's defaults, generated from them (comments kept); each model's [model] keys are in
// its table of docs/config.md.
TEST(ModelScenarioFiles, ValuesAreGeneratedFromTheModelsDefaults) {
  const bool update = std::getenv("TUBEMPC_UPDATE_DOCS") != nullptr;
  for (const ModelEntry* m : registeredModels()) {
    const std::string name(m->name);
    const std::string path = scenarioFile(name);
    std::string text = readFile(path);
    const std::string generated = withValuesOf(text, m->defaults());
    if (update && generated != text) {
      std::ofstream(path, std::ios::binary) << generated;
      text = generated;
    }
    EXPECT_EQ(generated, text) << path << ": its values are not the model's defaults; "
                               << "regenerate them with TUBEMPC_UPDATE_DOCS=1 "
                               << "(tests/config/config_docs_test.cpp)";
    EXPECT_TRUE(keysMissingFrom(text, path).empty()) << join(keysMissingFrom(text, path));
    const ScenarioConfig parsed = loadScenario(path);
    EXPECT_EQ(parsed.model.name, name);
    EXPECT_TRUE(differingKeys(parsed, m->defaults()).empty())
        << path << ":\n"
        << join(differingKeys(parsed, m->defaults()));
    for (const std::string& key : configKeyNames(name)) {
      if (key.rfind("model.", 0) != 0 || key == "model.name") continue;
      EXPECT_NE(configKeyTable("model: " + name).find("| `" + key.substr(6) + "` |"),
                std::string::npos)
          << key;
    }
  }
}

// ...and the generation keeps the comments and their column, rewrites a changed value (a
// string's too) and leaves other lines alone.
TEST(ModelScenarioFiles, GeneratingRewritesValuesAndKeepsComments) {
  const ScenarioConfig d = defaults();
  const std::string file = readFile(kExample);
  EXPECT_EQ(withValuesOf(file, d), file);
  const std::string changed = replaced(replaced(file, "margin = 0.25", "margin = 0.35"),
                                       "name = \"quadrotor\"  ", "name = \"q\"          ");
  EXPECT_NE(changed, file);
  EXPECT_EQ(withValuesOf(changed, d), file);
  EXPECT_EQ(withValuesOf("# a = 1\n[tube.braking]\npoints = 7  # the tail\n", d),
            "# a = 1\n[tube.braking]\npoints = 30  # the tail\n");
  EXPECT_EQ(withValuesOf("[tube]\nbounder = \"a#b\" # c\n", d),
            "[tube]\nbounder = \"trace\"  # c\n");
}

// A model's parameter of another model is an unknown key; a model-sized array of the wrong
// size names the model.
TEST(ModelScenarioFiles, KeysAndSizesFollowTheModel) {
  EXPECT_THROW(parseScenario("[model]\nname = \"cstr\"\nwall = 3.0\n", "x"), InvalidInput);
  try {
    parseScenario("[model]\nname = \"cstr\"\n[task]\nx0 = [0, 0, 0]\n", "x");
    ADD_FAILURE() << "a 3-entry x0 for a 2-state model was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("task.x0: expected an array of 2 numbers"),
              std::string::npos)
        << e.what();
  }
  const ScenarioConfig c = parseScenario("[model]\nname = \"quadtank\"\nh_max = 25.0\n", "x");
  EXPECT_EQ(c.task.x0.size(), 4);
  EXPECT_TRUE(differingKeys(c, findModel("quadtank").defaults()) ==
              std::vector<std::string>{"model.h_max"});
}

// ...and the check above can fail, for a missing key and for a changed value.
TEST(ExampleFile, AMissingKeyOrAChangedValueIsReported) {
  const std::string text = readFile(kExample);
  const std::string noPoints = replaced(text, "points = 30", "");
  EXPECT_EQ(keysMissingFrom(noPoints, "x"), std::vector<std::string>{"tube.braking.points"});
  // A renamed table: all its keys are missing.
  const std::string renamed = replaced(text, "[tube.braking]", "[tube.braking-gone]");
  EXPECT_EQ(keysMissingFrom(renamed, "x"),
            (std::vector<std::string>{"tube.braking.enabled", "tube.braking.input",
                                      "tube.braking.horizon", "tube.braking.points",
                                      "tube.braking.margin"}));
  const std::string changed = replaced(text, "margin = 0.25", "margin = 0.3");
  EXPECT_EQ(differingKeys(parseScenario(changed, "x"), defaults()),
            std::vector<std::string>{"tube.braking.margin"});
  EXPECT_THROW(keysMissingFrom("a = = 1", "x"), InvalidInput);
}

TEST(KeyDefinitions, ToTomlWritesEveryKeyAndDiffersWhereTheConfigDoes) {
  EXPECT_TRUE(keysMissingFrom(toToml(defaults()), "echo").empty());
  ScenarioConfig c = defaults();
  c.tube.loop.N = 2;
  c.sim.seed = 7;
  c.task.x0(1) = 1.5;
  EXPECT_EQ(differingKeys(c, defaults()),
            (std::vector<std::string>{"task.x0", "tube.N", "sim.seed"}));
}

// Every defined key is read by the parser, with its own name in the message: a date is no
// value of any key's type.
TEST(KeyDefinitions, EveryKeyIsParsedUnderItsDottedName) {
  for (const std::string& key : configKeyNames()) {
    const auto dot = key.rfind('.');
    const std::string toml = dot == std::string::npos ? key + " = 1979-05-27\n"
                                                      : "[" + key.substr(0, dot) + "]\n" +
                                                            key.substr(dot + 1) + " = 1979-05-27\n";
    std::string msg;
    try {
      parseScenario(toml, "t");
    } catch (const InvalidInput& e) {
      msg = e.what();
    }
    EXPECT_EQ(msg.rfind("t: " + key + ": expected ", 0), 0u) << toml << msg;
    EXPECT_NE(msg.find("(got a date)"), std::string::npos) << toml << msg;
  }
}

}  // namespace
}  // namespace tubempc
