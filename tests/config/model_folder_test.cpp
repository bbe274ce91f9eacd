// A model is named by its folder: every entry of the generated list is checked by folderEntry
// (scenario/model_folder.hpp) when the list is first used, with a short message naming both.
#include "tubempc/scenario/model_folder.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>
#include <string>

namespace tubempc {
namespace {

TEST(ModelFolder, AnEntryNamedByItsFolderPasses) {
  const ModelEntry& cstr = findModel("cstr");
  EXPECT_EQ(folderEntry("cstr", cstr), &cstr);
}

TEST(ModelFolder, AnEntryNamedOtherwiseIsAnErrorNamingTheFolderAndTheName) {
  try {
    folderEntry("heater", findModel("cstr"));
    ADD_FAILURE() << "the entry \"cstr\" of the folder models/heater/ was accepted";
  } catch (const std::logic_error& e) {
    EXPECT_STREQ(e.what(),
                 "models/heater/register.cpp registers the model \"cstr\": a model's name must be "
                 "its folder's");
  }
}

// The list went through the check: every registered model is the one of its folder.
TEST(ModelFolder, EveryRegisteredModelIsItsFoldersEntry) {
  ASSERT_FALSE(registeredModels().empty());
  for (const ModelEntry* e : registeredModels())
    EXPECT_TRUE(std::filesystem::exists(std::string(TUBEMPC_SOURCE_DIR) + "/models/" +
                                        std::string(e->name) + "/register.cpp"))
        << e->name;
}

}  // namespace
}  // namespace tubempc
