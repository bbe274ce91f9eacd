// Everything derived from the key definitions (key_table.hpp): parsing, the per-key range
// checks, unknown-key detection, writing TOML and the docs' key tables.
#include "tubempc/scenario/key_table.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include "tubempc/core/error.hpp"
#include "tubempc/scenario/config_keys.hpp"
#include "tubempc/scenario/model_registry.hpp"

namespace tubempc::keys {

std::string fmt(double v) {
  std::array<char, 64> buf{};
  const auto res = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), res.ptr);
}

void fail(const std::string& source, const std::string& key, const std::string& msg) {
  throw InvalidInput(source + ": " + key + ": " + msg);
}

namespace {

template <class... F>
struct Overloaded : F... {
  using F::operator()...;
};
// Clang before 17 does not deduce aggregate template arguments (P1816).
template <class... F>
Overloaded(F...) -> Overloaded<F...>;

// As fmt, but always a TOML float token: "3" would read back as an integer.
std::string fmtFloat(double v) {
  std::string s = fmt(v);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // 'n': inf, nan
  return s;
}

std::string dotted(std::string_view table, std::string_view key) {
  return table.empty() ? std::string(key) : std::string(table) + "." + std::string(key);
}

// "key[i]" (indices from 0) names one entry of an array.
std::string entry(const std::string& key, Eigen::Index i) {
  return key + "[" + std::to_string(i) + "]";
}

// An array key's number of entries for a model of these sizes.
Eigen::Index entriesFor(const Key& k, const ModelEntry& m) {
  switch (k.entries) {
    case kNx:
      return m.nx;
    case kNu:
      return m.nu;
    case kNw:
      return m.nw;
    default:
      return k.entries;
  }
}

// The table that holds `table` ("" for "model", "tube" for "tube.braking"); nullopt for "".
std::optional<std::string_view> parentOf(std::string_view table) {
  if (table.empty()) return std::nullopt;
  const auto dot = table.rfind('.');
  return dot == std::string_view::npos ? std::string_view{} : table.substr(0, dot);
}

// ---------------------------------------------------------------------------------------------
// Reading

// The optimal string alignment distance of a and b, ignoring case: the insertions, deletions,
// substitutions and swaps of neighbours that turn one into the other (the usual typos).
std::size_t editDistance(std::string_view a, std::string_view b) {
  const auto low = [](char ch) {
    return static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  };
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= n; ++i)
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = low(a[i - 1]) == low(b[j - 1]) ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && low(a[i - 1]) == low(b[j - 2]) && low(a[i - 2]) == low(b[j - 1]))
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[n][m];
}

// The largest distance at which a known name is still taken for what a mistyped one meant:
// a third of its letters, and never all of them (a one-letter name may only differ in case).
std::size_t nearEnough(std::string_view typed) {
  if (typed.size() < 2) return 0;
  return std::min(std::max<std::size_t>(1, typed.size() / 3), typed.size() - 1);
}

std::string typeName(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a float";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::date:
      return "a date";
    case toml::node_type::time:
      return "a time";
    case toml::node_type::date_time:
      return "a date-time";
    default:
      return "nothing";
  }
}

class Reader {
 public:
  Reader(const std::string& source, const std::vector<Table>& defs, const ModelEntry& model)
      : source_(source), defs_(defs), model_(model) {}

  // The keys of `spec` (then its sub-tables) from `t`; then anything else in `t` is an error.
  void table(const toml::table& t, const Table& spec, ScenarioConfig& c) const {
    std::set<std::string, std::less<>> known;
    for (const Key& k : spec.keys) {
      known.emplace(k.name);
      if (const toml::node* n = t.get(k.name)) value(*n, k, dotted(spec.name, k.name), c);
    }
    for (const Table& sub : defs_) {
      if (parentOf(sub.name) != spec.name) continue;
      const std::string_view local = sub.name.substr(spec.name.empty() ? 0 : spec.name.size() + 1);
      known.emplace(local);
      const toml::node* n = t.get(local);
      if (!n) continue;
      const auto* st = n->as_table();
      if (!st) fail(source_, std::string(sub.name), "expected a table (got " + typeName(*n) + ")");
      table(*st, sub, c);
    }
    for (auto&& [k, v] : t)
      if (!known.contains(k.str()))
        fail(source_, dotted(spec.name, k.str()),
             (v.is_table() ? "unknown table" : "unknown key") + didYouMean(spec, k.str()));
  }

 private:
  // " (did you mean tube.lambda_min?)" for a mistyped key or table of `spec`: its nearest key
  // or sub-table, or else a key or table of that name elsewhere; "" when nothing is close.
  std::string didYouMean(const Table& spec, std::string_view typed) const {
    // (name, dotted name) of every key and table, in definition order: the first of equally
    // near names wins.
    std::vector<std::pair<std::string_view, std::string>> here, elsewhere;
    for (const Table& t : defs_) {
      auto& into = t.name == spec.name ? here : elsewhere;
      for (const Key& k : t.keys) into.emplace_back(k.name, dotted(t.name, k.name));
      if (!parentOf(t.name)) continue;  // the top level has no name
      const std::size_t dot = t.name.rfind('.');
      (*parentOf(t.name) == spec.name ? here : elsewhere)
          .emplace_back(t.name.substr(dot == std::string_view::npos ? 0 : dot + 1), t.name);
    }
    const std::string* best = nullptr;
    std::size_t bestDistance = nearEnough(typed) + 1;
    for (const auto& [name, full] : here)
      if (const std::size_t e = editDistance(typed, name); e < bestDistance) {
        best = &full;
        bestDistance = e;
      }
    // Else a name put in the wrong table (`fine_period` under [tube]).
    for (const auto& [name, full] : elsewhere)
      if (!best && editDistance(typed, name) == 0) best = &full;
    return best ? " (did you mean " + *best + "?)" : "";
  }

  void value(const toml::node& n, const Key& k, const std::string& key, ScenarioConfig& c) const {
    std::visit(Overloaded{
                   [&](double* out) { *out = number(n, key); },
                   [&](int* out) {
                     const std::int64_t v = int64(n, key);
                     if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
                       fail(source_, key, "integer out of range (got " + std::to_string(v) + ")");
                     *out = static_cast<int>(v);
                   },
                   [&](std::uint64_t* out) {
                     const std::int64_t v = int64(n, key);
                     if (v < 0) fail(source_, key, "must be >= 0 (got " + std::to_string(v) + ")");
                     *out = static_cast<std::uint64_t>(v);
                   },
                   [&](bool* out) {
                     const auto* b = n.as_boolean();
                     if (!b) fail(source_, key, "expected a boolean (got " + typeName(n) + ")");
                     *out = b->get();
                   },
                   [&](std::string* out) {
                     const auto* s = n.as_string();
                     if (!s) fail(source_, key, "expected a string (got " + typeName(n) + ")");
                     *out = s->get();
                   },
                   [&](VecX* out) { *out = vector(n, entriesFor(k, model_), key); },
                   [&](const Choice& out) {
                     const auto* s = n.as_string();
                     if (!s) fail(source_, key, "expected a string (got " + typeName(n) + ")");
                     const std::string& v = s->get();
                     std::string list;
                     for (std::size_t i = 0; i < out.names.size(); ++i) {
                       if (v == out.names[i]) return out.set(out.at, i);
                       list += (list.empty() ? "\"" : ", \"") + std::string(out.names[i]) + "\"";
                     }
                     fail(source_, key, "must be one of " + list + " (got \"" + v + "\")");
                   },
               },
               k.field.ref(c));
  }

  double number(const toml::node& n, const std::string& key) const {
    if (const auto* f = n.as_floating_point()) return f->get();
    if (const auto* i = n.as_integer()) return static_cast<double>(i->get());
    fail(source_, key, "expected a number (got " + typeName(n) + ")");
  }

  std::int64_t int64(const toml::node& n, const std::string& key) const {
    if (const auto* i = n.as_integer()) return i->get();
    if (const auto* f = n.as_floating_point())
      fail(source_, key, "expected an integer (got " + fmtFloat(f->get()) + ")");
    fail(source_, key, "expected an integer (got " + typeName(n) + ")");
  }

  VecX vector(const toml::node& n, Eigen::Index size, const std::string& key) const {
    const std::string expected = "expected an array of " + std::to_string(size) + " numbers";
    const auto* a = n.as_array();
    if (!a) fail(source_, key, expected + " (got " + typeName(n) + ")");
    if (static_cast<Eigen::Index>(a->size()) != size)
      fail(source_, key, expected + " (got " + std::to_string(a->size()) + " entries)");
    VecX v(size);
    for (Eigen::Index i = 0; i < size; ++i) {
      const toml::node& e = *a->get(static_cast<std::size_t>(i));
      if (const auto* f = e.as_floating_point())
        v(i) = f->get();
      else if (const auto* k = e.as_integer())
        v(i) = static_cast<double>(k->get());
      else
        fail(source_, key, expected + " (entry " + std::to_string(i) + " is " + typeName(e) + ")");
    }
    return v;
  }

  const std::string& source_;
  const std::vector<Table>& defs_;
  const ModelEntry& model_;
};

toml::table parseToml(std::string_view text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw InvalidInput(source + ": line " + std::to_string(e.source().begin.line) + ": " +
                       std::string(e.description()));
  }
}

// The model.name of a TOML text, before anything else is read: it picks the keys.
std::string modelName(const toml::table& root, const std::string& source) {
  const toml::node* m = root.get("model");
  if (!m || !m->is_table()) return kDefaultModel;
  const toml::node* n = m->as_table()->get("name");
  if (!n) return kDefaultModel;
  const auto* s = n->as_string();
  if (!s) fail(source, "model.name", "expected a string (got " + typeName(*n) + ")");
  return s->get();
}

// ---------------------------------------------------------------------------------------------
// Range checks

const char* opText(Bound::Op op) {
  switch (op) {
    case Bound::Op::Gt:
      return ">";
    case Bound::Op::Ge:
      return ">=";
    case Bound::Op::Lt:
      return "<";
    case Bound::Op::Le:
      return "<=";
    case Bound::Op::In:
      return "in";
  }
  return "?";
}

bool passes(const Bound& b, double v) {
  switch (b.op) {
    case Bound::Op::Gt:
      return v > b.value;
    case Bound::Op::Ge:
      return v >= b.value;
    case Bound::Op::Lt:
      return v < b.value;
    case Bound::Op::Le:
      return v <= b.value;
    case Bound::Op::In:
      return b.value <= v && v <= b.hi;
  }
  return false;
}

// "> 0", "< pi/2", "in [-1e6, 1e6]", "<= 16 (the controller's fixed workspace)"; integer keys
// write their bounds as integers.
std::string boundText(const Bound& b, bool integer) {
  const auto num = [integer](double v) {
    return integer ? std::to_string(static_cast<long long>(v)) : fmt(v);
  };
  std::string s = std::string(opText(b.op)) + " ";
  if (!b.shown.empty())
    s += b.shown;
  else if (b.op == Bound::Op::In)
    s += "[" + num(b.value) + ", " + num(b.hi) + "]";
  else
    s += num(b.value);
  return s + std::string(b.why);
}

class Checker {
 public:
  Checker(const std::string& source, const ModelEntry& model) : source_(source), model_(model) {}

  void key(const Key& k, const std::string& key, const ScenarioConfig& c) const {
    std::visit(
        Overloaded{
            [&](const double* v) { number(k.range, key, *v, true); },
            [&](const int* v) {
              for (const Bound& b : k.range.bounds)
                if (!passes(b, *v))
                  fail(key, "must be " + boundText(b, true) + " (got " + std::to_string(*v) + ")");
            },
            [&](const std::uint64_t* v) {
              // TOML integers are signed 64-bit: a larger value could not be written back.
              if (*v > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
                fail(key, "must be < 2^63 (got " + std::to_string(*v) + ")");
            },
            [&](const bool*) {},
            [&](const ConstChoice&) {},  // read as one of its names
            [&](const std::string* v) { string(k.range, key, *v); },
            [&](const VecX* v) {
              const Eigen::Index n = entriesFor(k, model_);
              if (v->size() != n)
                fail(key, "expected " + std::to_string(n) + " entries for model " +
                              std::string(model_.name) + " (got " + std::to_string(v->size()) +
                              ")");
              // Every entry finite first, then each entry's bounds.
              if (k.range.finite)
                for (Eigen::Index i = 0; i < v->size(); ++i)
                  if (!std::isfinite((*v)(i)))
                    fail(entry(key, i), "must be a finite number (got " + fmt((*v)(i)) + ")");
              for (Eigen::Index i = 0; i < v->size(); ++i)
                number(k.range, entry(key, i), (*v)(i), false);
            },
        },
        k.field.get(c));
  }

 private:
  [[noreturn]] void fail(const std::string& key, const std::string& msg) const {
    keys::fail(source_, key, msg);
  }

  void number(const Range& r, const std::string& key, double v, bool checkFinite) const {
    if (checkFinite && r.finite && !std::isfinite(v))
      fail(key, "must be a finite number (got " + fmt(v) + ")");
    for (const Bound& b : r.bounds)
      if (!passes(b, v)) fail(key, "must be " + boundText(b, false) + " (got " + fmt(v) + ")");
  }

  void string(const Range& r, const std::string& key, const std::string& v) const {
    if (r.plainName && (v.empty() || v == "." || v == ".." ||
                        v.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                            "0123456789._-") != std::string::npos))
      fail(key,
           "must be a non-empty name of letters, digits, '.', '_' and '-' (got \"" + v + "\")");
  }

  const std::string& source_;
  const ModelEntry& model_;
};

// ---------------------------------------------------------------------------------------------
// Writing

// TOML basic string with the escapes TOML requires.
std::string quote(const std::string& s) {
  std::string out = "\"";
  for (unsigned char ch : s) {
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += static_cast<char>(ch);
    } else if (ch < 0x20 || ch == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", ch);
      out += buf;
    } else {
      out += static_cast<char>(ch);
    }
  }
  return out + "\"";
}

std::string tomlValue(const ConstField& f) {
  return std::visit(Overloaded{
                        [](const double* v) { return fmtFloat(*v); },
                        [](const int* v) { return std::to_string(*v); },
                        [](const std::uint64_t* v) { return std::to_string(*v); },
                        [](const bool* v) { return std::string(*v ? "true" : "false"); },
                        [](const std::string* v) { return quote(*v); },
                        [](const ConstChoice& v) { return quote(std::string(v.name())); },
                        [](const VecX* v) {
                          std::string out = "[";
                          for (Eigen::Index i = 0; i < v->size(); ++i)
                            out += (i ? ", " : "") + fmtFloat((*v)(i));
                          return out + "]";
                        },
                    },
                    f);
}

// ---------------------------------------------------------------------------------------------
// Docs

// A default as the docs write it: below 1, scientific notation where it is at least two
// characters shorter (1e-4, 2e-5; 0.02, 0.001), otherwise fixed, with ".0" (10.0, 1000.0).
std::string docNumber(double v) {
  if (!std::isfinite(v)) return fmt(v);
  std::array<char, 64> buf{};
  auto res = std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::fixed);
  std::string fixed(buf.data(), res.ptr);
  res = std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::scientific);
  std::string sci(buf.data(), res.ptr);
  // "2e-05" -> "2e-5", "1e+00" -> "1e0".
  const auto e = sci.find('e');
  std::string exp = sci.substr(e + 1);
  const bool negative = exp[0] == '-';
  exp = exp.substr(exp[0] == '-' || exp[0] == '+' ? 1 : 0);
  exp.erase(0, std::min(exp.find_first_not_of('0'), exp.size() - 1));
  sci = sci.substr(0, e + 1) + (negative ? "-" : "") + exp;
  if (std::abs(v) < 1 && v != 0 && sci.size() + 2 <= fixed.size()) return sci;
  if (fixed.find('.') == std::string::npos) fixed += ".0";
  return fixed;
}

// A markdown cell: '|' would end it.
std::string cell(std::string_view s) {
  std::string out;
  for (char ch : s) {
    if (ch == '|') out += '\\';
    out += ch;
  }
  return out;
}

// "3", or the model's size by name.
std::string entriesText(const Key& k) {
  switch (k.entries) {
    case kNx:
      return "`nx`";
    case kNu:
      return "`nu`";
    case kNw:
      return "`nw`";
    default:
      return std::to_string(k.entries);
  }
}

std::string docType(const Key& k, const ConstField& f) {
  return std::visit(Overloaded{
                        [](const double*) { return std::string("float"); },
                        [](const int*) { return std::string("integer"); },
                        [](const std::uint64_t*) { return std::string("integer"); },
                        [](const bool*) { return std::string("boolean"); },
                        [](const std::string*) { return std::string("string"); },
                        [](const ConstChoice&) { return std::string("string"); },
                        [&k](const VecX*) { return entriesText(k) + " numbers"; },
                    },
                    f);
}

std::string docDefault(const ConstField& f) {
  return std::visit(Overloaded{
                        [](const double* v) { return docNumber(*v); },
                        [](const int* v) { return std::to_string(*v); },
                        [](const std::uint64_t* v) { return std::to_string(*v); },
                        [](const bool* v) { return std::string(*v ? "true" : "false"); },
                        [](const std::string* v) { return "`\"" + *v + "\"`"; },
                        [](const ConstChoice& v) { return "`\"" + std::string(v.name()) + "\"`"; },
                        [](const VecX* v) {
                          std::string out = "`[";
                          for (Eigen::Index i = 0; i < v->size(); ++i)
                            out += (i ? ", " : "") + docNumber((*v)(i));
                          return out + "]`";
                        },
                    },
                    f);
}

bool isLower(Bound::Op op) { return op == Bound::Op::Gt || op == Bound::Op::Ge; }
bool isUpper(Bound::Op op) { return op == Bound::Op::Lt || op == Bound::Op::Le; }

// The bounds of a range for the docs: a bound that a later one of the same side implies is
// left out (model.kT: "> 0", then "> 0.5" shows as "> 0.5"); integers from lo to hi read
// "lo to hi".
std::string boundsText(const Range& r, bool integer) {
  std::vector<const Bound*> shown;
  for (std::size_t i = 0; i < r.bounds.size(); ++i) {
    const Bound& b = r.bounds[i];
    bool implied = false;
    for (std::size_t j = i + 1; j < r.bounds.size(); ++j) {
      const Bound& c = r.bounds[j];
      if ((isLower(b.op) && isLower(c.op) && c.value >= b.value) ||
          (isUpper(b.op) && isUpper(c.op) && c.value <= b.value))
        implied = true;
    }
    if (!implied) shown.push_back(&b);
  }
  if (integer && shown.size() == 2 && shown[0]->op == Bound::Op::Ge &&
      shown[1]->op == Bound::Op::Le && shown[0]->why.empty())
    return std::to_string(static_cast<long long>(shown[0]->value)) + " to " +
           std::to_string(static_cast<long long>(shown[1]->value)) + std::string(shown[1]->why);
  std::string s;
  for (const Bound* b : shown) s += (s.empty() ? "" : " and ") + boundText(*b, integer);
  return s;
}

std::string docRange(const Key& k, const ConstField& f) {
  const Range& r = k.range;
  const std::string own =
      std::visit(Overloaded{
                     [&r](const double*) {
                       std::string s = boundsText(r, false);
                       if (r.finite && s.empty()) s = "finite";
                       if (!r.finite) s += ", may be infinite";
                       return s;
                     },
                     [&r](const int*) { return boundsText(r, true); },
                     [](const std::uint64_t*) { return std::string(">= 0 and < 2^63"); },
                     [](const bool*) { return std::string(); },
                     [&r](const std::string*) {
                       std::string s;
                       if (r.plainName)
                         s = "non-empty; only letters, digits, `.`, `_`, `-`; not `.` or `..`";
                       return s;
                     },
                     [](const ConstChoice& c) {
                       std::string s;
                       for (std::string_view a : c.names)
                         s += (s.empty() ? "`\"" : ", `\"") + std::string(a) + "\"`";
                       return s;
                     },
                     [&](const VecX*) {
                       const std::string each = boundsText(r, false);
                       return entriesText(k) + " entries" +
                              (!each.empty() ? ", each " + each
                               : r.finite    ? ", each finite"
                                             : "");
                     },
                 },
                 f);
  if (own.empty() && k.also.empty()) return "`true` or `false`";
  if (own.empty()) return k.also;
  if (k.also.empty()) return own;
  return own + "; " + k.also;
}

// A key table of docs/config.md: a TOML table of the common keys ("tube"), or the [model]
// table of one registered model ("model: cstr"), with the defaults it is shown with.
struct DocTable {
  std::string label;
  const Table* table;
  ScenarioConfig defaults;
};

const std::vector<DocTable>& docTables() {
  static const std::vector<DocTable> d = [] {
    std::vector<DocTable> out;
    // The common keys are shown with the default scenario's values.
    const ScenarioConfig common = findModel(kDefaultModel).defaults();
    for (const Table& t : commonDefinitions()) out.push_back({std::string(t.name), &t, common});
    for (const ModelEntry* m : registeredModels())
      for (const Table& t : definitions(m->name))
        if (t.name == "model") out.push_back({"model: " + std::string(m->name), &t, m->defaults()});
    return out;
  }();
  return d;
}

const DocTable& tableNamed(std::string_view label) {
  for (const DocTable& t : docTables())
    if (t.label == label) return t;
  throw std::out_of_range("no TOML table [" + std::string(label) + "] in the key definitions");
}

std::string marker(std::string_view table) {
  return "<!-- keys:begin [" + std::string(table.empty() ? "top level" : table) + "] -->";
}

constexpr std::string_view kEndMarker = "<!-- keys:end -->";

// The next occurrence of `text` at the start of a line, from `from` on (markers stand on lines
// of their own; quoted in prose they do not count).
std::size_t findAtLineStart(std::string_view md, std::string_view text, std::size_t from = 0) {
  for (std::size_t at = md.find(text, from); at != std::string_view::npos;
       at = md.find(text, at + 1))
    if (at == 0 || md[at - 1] == '\n') return at;
  return std::string_view::npos;
}

// The text between the begin marker of `table` (from the next line on) and the end marker;
// npos positions when absent.
struct Block {
  std::size_t begin = std::string_view::npos, end = std::string_view::npos;
  int count = 0;  // begin markers found
};

Block findBlock(std::string_view md, std::string_view table) {
  Block b;
  const std::string m = marker(table);
  for (std::size_t at = findAtLineStart(md, m); at != std::string_view::npos;
       at = findAtLineStart(md, m, at + 1)) {
    if (++b.count > 1) continue;
    const std::size_t eol = md.find('\n', at);
    if (eol == std::string_view::npos) break;
    b.begin = eol + 1;
    b.end = findAtLineStart(md, kEndMarker, b.begin);
  }
  return b;
}

}  // namespace

std::vector<Table> checkedDefinitions(std::vector<Table> tables) {
  const auto bad = [](const std::string& what, const std::string& problem) {
    throw std::logic_error("key definitions (src/scenario/config_keys.cpp): " + what + ": " +
                           problem);
  };
  if (tables.empty() || !tables.front().name.empty()) bad("tables", "the top level comes first");
  std::set<std::string, std::less<>> names;
  std::set<const void*> members;
  ScenarioConfig c;
  for (const Table& t : tables) {
    const std::string label = "[" + std::string(t.name) + "]";
    if (!names.insert(label).second) bad(label, "defined twice");
    if (const auto parent = parentOf(t.name);
        parent && !names.contains("[" + std::string(*parent) + "]"))
      bad(label, "comes before its parent table");
    for (const Key& k : t.keys) {
      const std::string key = dotted(t.name, k.name);
      if (!names.insert(key).second) bad(key, "defined twice");
      const Field f = k.field.ref(c);
      const void* member =
          std::visit(Overloaded{[](auto* p) -> const void* { return p; },
                                [](const Choice& c) -> const void* { return c.at; }},
                     f);
      if (!members.insert(member).second) bad(key, "binds to the member of another key");
      const bool vec = std::holds_alternative<VecX*>(f);
      const bool num = vec || std::holds_alternative<double*>(f) || std::holds_alternative<int*>(f);
      const bool str = std::holds_alternative<std::string*>(f);
      if (vec != (k.entries != 0)) bad(key, "`entries` is for arrays, and arrays need it");
      if (!num && !k.range.bounds.empty()) bad(key, "bounds on a key that is no number");
      if (!str && k.range.plainName) bad(key, "a string range on a key that is no string");
      if (!k.range.finite && !vec && !std::holds_alternative<double*>(f))
        bad(key, "orInfinite() on a key that is no float");
    }
  }
  return tables;
}

const std::vector<Table>& definitions(std::string_view model) {
  static std::mutex m;
  static std::map<std::string, std::vector<Table>, std::less<>> byModel;
  const ModelEntry& e = findModel(model);  // throws for an unknown name, before the lock
  std::lock_guard<std::mutex> g(m);
  if (const auto it = byModel.find(model); it != byModel.end()) return it->second;
  std::vector<Table> d = commonDefinitions();
  for (Table& t : d)
    if (t.name == "model")
      for (Key& k : e.keys()) t.keys.push_back(std::move(k));
  return byModel.emplace(std::string(model), checkedDefinitions(std::move(d))).first->second;
}

ScenarioConfig readKeys(std::string_view toml, const std::string& source) {
  const toml::table root = parseToml(toml, source);
  const std::string name = modelName(root, source);
  const ModelEntry* e = nullptr;
  try {
    e = &findModel(name);
  } catch (const InvalidInput& ex) {
    throw InvalidInput(source + ": " + ex.what());
  }
  ScenarioConfig c = e->defaults();
  const std::vector<Table>& defs = definitions(name);
  Reader(source, defs, *e).table(root, defs.front(), c);
  return c;
}

void checkKeys(const ScenarioConfig& c, const std::string& source) {
  const ModelEntry& e = findModel(c.model.name);
  const Checker k(source, e);
  for (const Table& t : definitions(c.model.name))
    for (const Key& key : t.keys) k.key(key, dotted(t.name, key.name), c);
}

std::string writeKeys(const ScenarioConfig& c) {
  std::ostringstream os;
  for (const Table& t : definitions(c.model.name)) {
    if (!t.name.empty()) os << "\n[" << t.name << "]\n";
    for (const Key& k : t.keys) os << k.name << " = " << tomlValue(k.field.get(c)) << "\n";
  }
  return os.str();
}

}  // namespace tubempc::keys

namespace tubempc {

using keys::Key;
using keys::Table;

std::vector<std::string> configTables() {
  std::vector<std::string> out;
  for (const keys::DocTable& t : keys::docTables()) out.push_back(t.label);
  return out;
}

nlohmann::json summarySettings(const ScenarioConfig& c) {
  using nlohmann::json;
  auto number = [](double v) { return std::isfinite(v) ? json(v) : json(keys::fmt(v)); };
  json out = json::object();
  for (const Table& t : keys::definitions(c.model.name))
    for (const Key& k : t.keys) {
      if (!k.summary) continue;
      std::string path = "/" + keys::dotted(t.name, k.name);
      std::replace(path.begin(), path.end(), '.', '/');  // tube.braking.enabled: nested
      out[json::json_pointer(path)] =
          std::visit(keys::Overloaded{
                         [&](const double* v) { return number(*v); },
                         [](const int* v) { return json(*v); },
                         [](const std::uint64_t* v) { return json(*v); },
                         [](const bool* v) { return json(*v); },
                         [](const std::string* v) { return json(*v); },
                         [](const keys::ConstChoice& v) { return json(std::string(v.name())); },
                         [&](const VecX* v) {
                           json a = json::array();
                           for (Eigen::Index i = 0; i < v->size(); ++i)
                             a.push_back(number((*v)(i)));
                           return a;
                         },
                     },
                     k.field.get(c));
    }
  return out;
}

std::vector<std::string> configKeyNames(std::string_view model) {
  std::vector<std::string> out;
  for (const Table& t : keys::definitions(model))
    for (const Key& k : t.keys) out.push_back(keys::dotted(t.name, k.name));
  return out;
}

std::string configKeyTable(std::string_view table) {
  const keys::DocTable& t = keys::tableNamed(table);
  const ScenarioConfig& d = t.defaults;
  std::string s =
      "| key | type | default | unit | meaning | valid range |\n"
      "| --- | --- | --- | --- | --- | --- |\n";
  for (const Key& k : t.table->keys) {
    const keys::ConstField f = k.field.get(d);
    const std::string cells[] = {"`" + std::string(k.name) + "`",
                                 keys::docType(k, f),
                                 keys::docDefault(f),
                                 std::string(k.unit),
                                 std::string(k.doc),
                                 keys::docRange(k, f)};
    std::string row = "|";
    for (const std::string& c : cells) row += c.empty() ? " |" : " " + keys::cell(c) + " |";
    s += row + "\n";
  }
  return s;
}

std::string configKeyTables() {
  std::string s;
  for (const keys::DocTable& t : keys::docTables()) {
    if (!s.empty()) s += "\n";
    s += keys::marker(t.label) + "\n" + configKeyTable(t.label) + std::string(keys::kEndMarker) +
         "\n";
  }
  return s;
}

std::string withConfigKeyTables(std::string_view markdown) {
  std::string md(markdown);
  // A model registered since the docs were written (docs/tutorial.md) gets a section with
  // empty markers after the last model's table; then every table is regenerated.
  std::size_t afterModels = 0;
  for (const keys::DocTable& t : keys::docTables()) {
    const keys::Block b = keys::findBlock(md, t.label);
    if (t.label.starts_with("model: ") && b.end != std::string::npos)
      afterModels = std::max(afterModels, md.find('\n', b.end) + 1);
  }
  for (const keys::DocTable& t : keys::docTables()) {
    if (afterModels == 0 || !t.label.starts_with("model: ") ||
        keys::findBlock(md, t.label).count > 0)
      continue;
    const std::string name = t.label.substr(7);
    const std::string section = "\n### The " + name + " (`name = \"" + name +
                                "\"`)\n\nIts states, inputs and units, in a sentence.\n\n" +
                                keys::marker(t.label) + "\n" + std::string(keys::kEndMarker) + "\n";
    md.insert(afterModels, section);
    afterModels += section.size();
  }
  for (const keys::DocTable& t : keys::docTables()) {
    const keys::Block b = keys::findBlock(md, t.label);
    if (b.begin == std::string::npos || b.end == std::string::npos) continue;
    md.replace(b.begin, b.end - b.begin, configKeyTable(t.label));
  }
  return md;
}

std::vector<std::string> configKeyTableMismatches(std::string_view md) {
  std::vector<std::string> out;
  std::set<std::string, std::less<>> known;
  for (const keys::DocTable& t : keys::docTables()) {
    const std::string label = "[" + (t.label.empty() ? std::string("top level") : t.label) + "]";
    known.insert(keys::marker(t.label));
    const keys::Block b = keys::findBlock(md, t.label);
    if (b.count == 0) {
      out.push_back(label + ": no `" + keys::marker(t.label) + "` marker");
      continue;
    }
    if (b.count > 1) out.push_back(label + ": " + std::to_string(b.count) + " begin markers");
    if (b.end == std::string_view::npos) {
      out.push_back(label + ": no `" + std::string(keys::kEndMarker) + "` after the begin marker");
      continue;
    }
    const std::string_view got = md.substr(b.begin, b.end - b.begin);
    const std::string want = configKeyTable(t.label);
    if (got == want) continue;
    // The first differing line, both versions.
    std::istringstream g{std::string(got)}, w{want};
    std::string gl, wl;
    int line = 0;
    while (true) {
      ++line;
      const bool gm = static_cast<bool>(std::getline(g, gl));
      const bool wm = static_cast<bool>(std::getline(w, wl));
      if (!gm) gl = "(end of table)";
      if (!wm) wl = "(end of table)";
      if (gl != wl || (!gm && !wm)) break;
    }
    out.push_back(label + ": line " + std::to_string(line) +
                  " of the key table differs from the key definitions\n  docs:        " + gl +
                  "\n  definitions: " + wl);
  }
  // Begin markers of tables that have no keys (a renamed or removed table).
  for (std::size_t at = keys::findAtLineStart(md, "<!-- keys:begin "); at != std::string_view::npos;
       at = keys::findAtLineStart(md, "<!-- keys:begin ", at + 1)) {
    const std::size_t close = md.find("-->", at);
    const std::string_view m =
        md.substr(at, close == std::string_view::npos ? std::string_view::npos : close + 3 - at);
    if (!known.contains(m)) out.push_back("unknown table marker `" + std::string(m) + "`");
  }
  return out;
}

std::vector<std::string> differingKeys(const ScenarioConfig& a, const ScenarioConfig& b) {
  std::vector<std::string> out;
  if (a.model.name != b.model.name) return {"model.name"};  // their parameters differ in kind
  for (const Table& t : keys::definitions(a.model.name))
    for (const Key& k : t.keys) {
      const bool same = std::visit(
          [](const auto& x, const auto& y) {
            using X = std::decay_t<decltype(x)>;
            using Y = std::decay_t<decltype(y)>;
            if constexpr (!std::is_same_v<X, Y>) {
              return false;
            } else if constexpr (std::is_same_v<X, keys::ConstChoice>) {
              return x.get(x.at) == y.get(y.at);
            } else if constexpr (std::is_same_v<X, const VecX*>) {
              return x->size() == y->size() && (x->array() == y->array()).all();
            } else {
              return *x == *y;
            }
          },
          k.field.get(a), k.field.get(b));
      if (!same) out.push_back(keys::dotted(t.name, k.name));
    }
  return out;
}

std::vector<std::string> keysMissingFrom(std::string_view toml, const std::string& source) {
  const toml::table root = keys::parseToml(toml, source);
  std::vector<std::string> out;
  for (const Table& t : keys::definitions(keys::modelName(root, source))) {
    // The table itself: each dotted component a table below the root.
    const toml::table* tt = &root;
    for (std::string_view rest = t.name; tt && !rest.empty();) {
      const auto dot = rest.find('.');
      const toml::node* n = tt->get(rest.substr(0, dot));
      tt = n ? n->as_table() : nullptr;
      rest = dot == std::string_view::npos ? std::string_view{} : rest.substr(dot + 1);
    }
    for (const Key& k : t.keys)
      if (!tt || !tt->get(k.name)) out.push_back(keys::dotted(t.name, k.name));
  }
  return out;
}

}  // namespace tubempc
