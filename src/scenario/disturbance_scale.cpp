// W scaled through the model's tagged keys (scenario/disturbance_scale.hpp).
#include "tubempc/scenario/disturbance_scale.hpp"

#include <cmath>
#include <cstdio>
#include <string>
#include <variant>

#include "tubempc/core/error.hpp"
#include "tubempc/core/format.hpp"
#include "tubempc/scenario/key_table.hpp"

namespace tubempc {

namespace {

// A suggested setting: three significant digits, as a user would type it.

}  // namespace

std::vector<std::string> scaleDisturbance(ScenarioConfig& c, double s) {
  if (!(std::isfinite(s) && s > 0))
    throw InvalidInput("the disturbance scale must be a positive finite number");
  std::vector<std::string> changed;
  for (const keys::Table& t : keys::definitions(c.model.name)) {
    if (t.name != "model") continue;
    for (const keys::Key& k : t.keys) {
      if (k.scalesW == keys::Key::WScale::None) continue;
      const double f = k.scalesW == keys::Key::WScale::Shape ? s : std::sqrt(s);
      const keys::Field field = k.field.ref(c);
      std::string value;
      if (double* const* v = std::get_if<double*>(&field)) {
        value = significant(** v *= f);
      } else if (VecX* const* x = std::get_if<VecX*>(&field)) {
        **x *= f;
        for (Eigen::Index i = 0; i < (*x)->size(); ++i)
          value += (i ? ", " : "[") + significant((**x)(i));
        value += "]";
      } else {
        throw InvalidInput("model." + std::string(k.name) + " sizes W but is not a number");
      }
      changed.push_back("model." + std::string(k.name) + " = " + value);
    }
  }
  if (changed.empty())
    throw InvalidInput("model " + c.model.name + " tags no [model] key as sizing W (scalesW)");
  return changed;
}

}  // namespace tubempc
