// Every model's section of docs/config.md says what its states, inputs and units are. The
// section that regenerating the docs adds for a new model (withConfigKeyTables, docs/tutorial.md
// step 3) carries a placeholder sentence for that; no shipped section may keep it.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "tubempc/scenario/config_keys.hpp"
#include "tubempc/scenario/model_registry.hpp"

namespace tubempc {
namespace {

const std::string kDocs = std::string(TUBEMPC_SOURCE_DIR) + "/docs/config.md";

using testing::readFile;

std::string beginMarker(const std::string& model) {
  return "<!-- keys:begin [model: " + model + "] -->";
}

// `docs` as regenerating it makes them when the model's section is missing.
std::string withSectionRegenerated(const std::string& docs, const std::string& model) {
  const std::string end = "<!-- keys:end -->\n";
  const auto at = docs.find(beginMarker(model));
  EXPECT_NE(at, std::string::npos) << model;
  if (at == std::string::npos) return docs;
  std::string without = docs;
  without.erase(at, docs.find(end, at) + end.size() - at);
  return withConfigKeyTables(without);
}

// The text of the model's section before its key table: from the heading above the table's
// begin marker to the marker. Empty when the docs have no table for the model.
std::string sectionText(const std::string& docs, const std::string& model) {
  const auto marker = docs.find(beginMarker(model));
  if (marker == std::string::npos) return "";
  const auto heading = docs.rfind("\n### ", marker);
  const auto start = heading == std::string::npos ? 0 : heading;
  return docs.substr(start, marker - start);
}

// The sentence the generator writes, taken from a section it adds (so that this test follows
// the generator's wording): the text between the new heading's line and its markers.
std::string generatedPlaceholder(const std::string& docs) {
  const std::string text = sectionText(withSectionRegenerated(docs, "pendulum"), "pendulum");
  const auto body = text.find('\n', 1);
  if (body == std::string::npos) return "";
  const auto first = text.find_first_not_of('\n', body);
  const auto last = text.find_last_not_of('\n');
  return first == std::string::npos ? "" : text.substr(first, last + 1 - first);
}

// The registered models whose section in `docs` still holds `placeholder`.
std::vector<std::string> modelsWithPlaceholder(const std::string& docs,
                                               const std::string& placeholder) {
  std::vector<std::string> out;
  for (const ModelEntry* e : registeredModels())
    if (sectionText(docs, std::string(e->name)).find(placeholder) != std::string::npos)
      out.emplace_back(e->name);
  return out;
}

TEST(ModelDocs, EveryModelsSectionDescribesTheModel) {
  const std::string docs = readFile(kDocs);
  const std::string placeholder = generatedPlaceholder(docs);
  ASSERT_GT(placeholder.size(), 10u) << "no sentence in a regenerated section";
  ASSERT_EQ(placeholder.find("<!--"), std::string::npos) << placeholder;
  for (const std::string& m : modelsWithPlaceholder(docs, placeholder))
    ADD_FAILURE() << kDocs << ": the section of model " << m << " still says \"" << placeholder
                  << "\": write what the model's states, inputs and units are instead";
}

// ...and the check can fail: a section that regenerating adds keeps the placeholder until it
// is written.
TEST(ModelDocs, ARegeneratedSectionHoldsThePlaceholder) {
  const std::string docs = readFile(kDocs);
  const std::string placeholder = generatedPlaceholder(docs);
  EXPECT_EQ(modelsWithPlaceholder(withSectionRegenerated(docs, "cstr"), placeholder),
            std::vector<std::string>{"cstr"});
}

}  // namespace
}  // namespace tubempc
