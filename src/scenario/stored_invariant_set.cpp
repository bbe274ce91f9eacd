#include "tubempc/scenario/stored_invariant_set.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include "tubempc/core/error.hpp"

namespace tubempc {

namespace {
using nlohmann::json;

const json& field(const json& j, const char* key, const std::string& source) {
  if (!j.contains(key)) throw InvalidInput(source + ": " + key + ": missing");
  return j.at(key);
}

// The number v, or InvalidInput(message).
double finite(const json& v, const std::string& message) {
  if (!v.is_number() || !std::isfinite(v.get<double>())) throw InvalidInput(message);
  return v.get<double>();
}

double number(const json& j, const char* key, const std::string& source) {
  return finite(field(j, key, source), source + ": " + key + ": not a finite number");
}

VecX vector(const json& v, const std::string& what) {
  if (!v.is_array() || v.empty()) throw InvalidInput(what + ": not a non-empty array");
  VecX out(static_cast<Eigen::Index>(v.size()));
  for (std::size_t i = 0; i < v.size(); ++i)
    out(static_cast<Eigen::Index>(i)) =
        finite(v[i], what + ": entry " + std::to_string(i + 1) + " is not a finite number");
  return out;
}

MatXX matrix(const json& j, const char* key, const std::string& source) {
  const json& v = field(j, key, source);
  const std::string what = source + ": " + key;
  if (!v.is_array() || v.empty()) throw InvalidInput(what + ": not an array of rows");
  MatXX out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const VecX row = vector(v[i], what + ": row " + std::to_string(i + 1));
    if (i == 0) out.resize(static_cast<Eigen::Index>(v.size()), row.size());
    if (row.size() != out.cols()) throw InvalidInput(what + ": rows of different lengths");
    out.row(static_cast<Eigen::Index>(i)) = row.transpose();
  }
  return out;
}
}  // namespace

StoredInvariantSet parseStoredInvariantSet(std::string_view text, const std::string& source) {
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object())
    throw InvalidInput(source + ": not a JSON object (the output of `tubempc invariant --json`)");
  if (j.contains("error")) throw InvalidInput(source + ": holds no set: " + j.at("error").dump());
  StoredInvariantSet s;
  for (auto [key, out] : {std::pair{"model", &s.model}, {"size", &s.size}}) {
    const json& v = field(j, key, source);
    if (!v.is_string()) throw InvalidInput(source + ": " + key + ": not a string");
    *out = v.get<std::string>();
  }
  s.xref = vector(field(j, "x_ref", source), source + ": x_ref");
  s.uref = vector(field(j, "u_ref", source), source + ": u_ref");
  s.Q = matrix(j, "Q_ref", source);
  s.K = matrix(j, "K_ref", source);
  s.lambda = number(j, "lambda", source);
  s.kappa = number(j, "kappa", source);
  s.radius = number(j, "radius", source);
  s.smallestTrace = number(j, "smallest_trace", source);
  s.scale = number(j, "scale", source);
  if (!(s.lambda > 0 && s.kappa > 0))
    throw InvalidInput(source + ": lambda and kappa must be positive");
  return s;
}

}  // namespace tubempc
