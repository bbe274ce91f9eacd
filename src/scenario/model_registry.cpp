// Looking up a registered model, and what the outputs say about it.
#include "tubempc/scenario/model_registry.hpp"

#include <cmath>
#include <stdexcept>

#include "tubempc/core/error.hpp"
#include "tubempc/core/format.hpp"
#include "tubempc/scenario/model_folder.hpp"

namespace tubempc {

const ModelEntry& findModel(std::string_view name) {
  std::string list;
  for (const ModelEntry* e : registeredModels()) {
    if (e->name == name) return *e;
    list += (list.empty() ? "" : ", ") + std::string(e->name);
  }
  throw InvalidInput("model.name: unknown model '" + std::string(name) + "' (available: " + list +
                     ")");
}

const BounderEntry& ModelEntry::bounder(std::string_view b) const {
  std::string list;
  for (const BounderEntry& e : bounders)
    for (std::string_view n : e.names) {
      if (n == b) return e;
      list += (list.empty() ? "\"" : ", \"") + std::string(n) + "\"";
    }
  throw InvalidInput("model " + std::string(name) + " has the bounders " + list + " (got \"" +
                     std::string(b) + "\")");
}

const ModelEntry* folderEntry(std::string_view folder, const ModelEntry& entry) {
  if (entry.name != folder)
    throw std::logic_error("models/" + std::string(folder) +
                           "/register.cpp registers the model \"" + std::string(entry.name) +
                           "\": a model's name must be its folder's");
  return &entry;
}

std::string ModelInfo::constraintText(int k) const {
  std::string lhs;
  for (Eigen::Index i = 0; i < C.rows(); ++i) {
    const double a = C(i, k);
    if (a == 0) continue;
    const std::string name = i < static_cast<Eigen::Index>(states.size())
                                 ? states[static_cast<std::size_t>(i)].name
                                 : "x" + std::to_string(i + 1);
    const std::string mag = std::abs(a) == 1 ? "" : significant(std::abs(a), 6) + " ";
    if (lhs.empty())
      lhs = (a < 0 ? "-" : "") + mag + name;
    else
      lhs += (a < 0 ? " - " : " + ") + mag + name;
  }
  if (lhs.empty()) lhs = "0";
  return lhs + " <= " + significant(c(k), 6);
}

}  // namespace tubempc
