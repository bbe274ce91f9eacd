// An unknown key or table names the known one it is nearest to (src/scenario/key_table.cpp): a
// typo within a third of the name's letters (case ignored, neighbours swapped counting once),
// or a name that belongs to another table.
#include <gtest/gtest.h>

#include <string>

#include "tubempc/compose/load_scenario.hpp"
#include "tubempc/core/error.hpp"

namespace tubempc {
namespace {

std::string errorOf(const std::string& toml) {
  try {
    parseScenario(toml, "config.toml");
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(KeySuggestion, ATypoNamesTheNearestKeyOfItsTable) {
  EXPECT_EQ(errorOf("[sim]\nrunz = 3\n"),
            "config.toml: sim.runz: unknown key (did you mean sim.runs?)");
  EXPECT_EQ(errorOf("tube.lamda_min = 0.2\n"),
            "config.toml: tube.lamda_min: unknown key (did you mean tube.lambda_min?)");
  EXPECT_EQ(errorOf("[tube]\ndealy = 0.02\n"),  // two neighbours swapped
            "config.toml: tube.dealy: unknown key (did you mean tube.delay?)");
  EXPECT_EQ(errorOf("[tube]\nn = 3\n"), "config.toml: tube.n: unknown key (did you mean tube.N?)");
  EXPECT_EQ(errorOf("[tube.braking]\nhorizont = 3\n"),
            "config.toml: tube.braking.horizont: unknown key (did you mean tube.braking.horizon?)");
  EXPECT_EQ(errorOf("scenarios = \"x\"\n"),
            "config.toml: scenarios: unknown key (did you mean scenario?)");
  // A model's own parameters are keys of [model] like any other.
  EXPECT_EQ(errorOf("[model]\nname = \"cstr\"\nk00 = 1e10\n"),
            "config.toml: model.k00: unknown key (did you mean model.k0?)");
}

TEST(KeySuggestion, AKeyOfAnotherTableIsNamedWithItsTable) {
  EXPECT_EQ(errorOf("[tube]\nfine_period = 1e-4\n"),
            "config.toml: tube.fine_period: unknown key (did you mean sim.fine_period?)");
  EXPECT_EQ(errorOf("runs = 3\n"), "config.toml: runs: unknown key (did you mean sim.runs?)");
  EXPECT_EQ(errorOf("[braking]\nenabled = false\n"),
            "config.toml: braking: unknown table (did you mean tube.braking?)");
}

TEST(KeySuggestion, ATypoInATableNamesTheTable) {
  EXPECT_EQ(errorOf("[smi]\nruns = 3\n"), "config.toml: smi: unknown table (did you mean sim?)");
  EXPECT_EQ(errorOf("[tube.brakign]\nenabled = false\n"),
            "config.toml: tube.brakign: unknown table (did you mean tube.braking?)");
}

// Nothing close: the message stays as it was, with no guess.
TEST(KeySuggestion, NoSuggestionWhenNothingIsClose) {
  EXPECT_EQ(errorOf("[sim]\nbanana = 1\n"), "config.toml: sim.banana: unknown key");
  EXPECT_EQ(errorOf("[tube]\nx = 1\n"), "config.toml: tube.x: unknown key");  // not N or R
  EXPECT_EQ(errorOf("[simulation]\nruns = 3\n"), "config.toml: simulation: unknown table");
  // Another model's parameter is no key of this one's.
  EXPECT_EQ(errorOf("[model]\nname = \"cstr\"\nwall = 3.0\n"),
            "config.toml: model.wall: unknown key");
}

}  // namespace
}  // namespace tubempc
