// A model is named by its folder (docs/models.md, "The model seam"): the generated list of
// registered models (cmake/model_list.cpp.in) passes every entry through folderEntry.
#pragma once
#include <string_view>

#include "tubempc/scenario/model_registry.hpp"

namespace tubempc {

/// `entry`, the one models/<folder>/register.cpp defines. Throws std::logic_error (a
/// registration error, not bad input) "models/<folder>/register.cpp registers the model
/// "<name>": a model's name must be its folder's" when they differ: scenarios and results find
/// a model by its name, the build, the docs and the tests by its folder.
const ModelEntry* folderEntry(std::string_view folder, const ModelEntry& entry);

}  // namespace tubempc
