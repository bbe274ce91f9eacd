// The definition of a scenario key and the code derived from the definitions (internal to
// src/scenario/). Every key of docs/config.md is one `Key` in src/scenario/config_keys.cpp: its
// name, where it lives in ScenarioConfig (its type follows from the member's, its default is the
// member's initialiser in include/tubempc/scenario/scenario.hpp), its valid range, unit and doc.
// Parsing, the per-key range checks, unknown-key detection, toToml and the key tables of
// docs/config.md all read these definitions; the checks that involve several keys stay explicit
// code in validateScenario (src/compose/load_scenario.cpp).
#pragma once
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>
#include <vector>

#include "tubempc/scenario/scenario.hpp"

namespace tubempc::keys {

/// A member of an enum type E (scenario.hpp): a string key whose value is one of
/// choiceNames(E{}), the enum's value its index there.
struct Choice {
  void* at;
  std::span<const std::string_view> names;
  std::size_t (*get)(const void*);
  void (*set)(void*, std::size_t);
};
struct ConstChoice {
  const void* at;
  std::span<const std::string_view> names;
  std::size_t (*get)(const void*);
  std::string_view name() const { return names[get(at)]; }
};

/// The member a key binds to; the alternative is the key's TOML type (float, integer, integer
/// >= 0, boolean, string, array of numbers, a string of a few names).
using Field = std::variant<double*, int*, std::uint64_t*, bool*, std::string*, VecX*, Choice>;
using ConstField = std::variant<const double*, const int*, const std::uint64_t*, const bool*,
                                const std::string*, const VecX*, ConstChoice>;

namespace detail {
template <class T>
std::size_t choiceIndex(const void* p) {
  return static_cast<std::size_t>(*static_cast<const T*>(p));
}
template <class T>
Field field(T* p) {
  if constexpr (std::is_enum_v<T>)
    return Choice{p, choiceNames(T{}), choiceIndex<T>,
                  [](void* q, std::size_t i) { *static_cast<T*>(q) = static_cast<T>(i); }};
  else
    return p;
}
template <class T>
ConstField constField(const T* p) {
  if constexpr (std::is_enum_v<T>)
    return ConstChoice{p, choiceNames(T{}), choiceIndex<T>};
  else
    return p;
}
}  // namespace detail

struct Binding {
  Field (*ref)(ScenarioConfig&);
  ConstField (*get)(const ScenarioConfig&);
};

/// The member c.*m1.*m2... of a ScenarioConfig (a fold over .*): at<&ScenarioConfig::tube,
/// &TubeConfig::eps>.
template <auto... Members>
inline constexpr Binding at{
    [](ScenarioConfig& c) -> Field { return detail::field(&(c.*....*Members)); },
    [](const ScenarioConfig& c) -> ConstField { return detail::constField(&(c.*....*Members)); }};

/// One bound of a valid range. A value v passes when `v op value` holds (In: value <= v <= hi);
/// NaN passes none.
struct Bound {
  enum class Op { Gt, Ge, Lt, Le, In } op;
  double value = 0, hi = 0;
  std::string_view shown = {};  ///< the bound as messages and docs write it; empty: the number
  std::string_view why = {};    ///< written right after the bound (", for ..." or " (...)")
};

/// The valid range of a key (of each entry, for arrays), checked in this order: finiteness,
/// then the bounds one by one. Messages: "must be a finite number (got v)", "must be <op>
/// <bound><why> (got v)". A choice (an enum member) reads only its names: "must be one of "a",
/// "b" (got "x")".
struct Range {
  bool finite = true;  ///< floats: NaN and infinities are rejected first
  std::vector<Bound> bounds;
  bool plainName = false;  ///< strings: one plain path component (a folder name)

  Range gt(double v) const { return with({Bound::Op::Gt, v}); }
  Range ge(double v) const { return with({Bound::Op::Ge, v}); }
  Range lt(double v) const { return with({Bound::Op::Lt, v}); }
  Range le(double v) const { return with({Bound::Op::Le, v}); }
  Range within(double lo, double hi) const { return with({Bound::Op::In, lo, hi}); }
  /// Integers lo..hi: ">= lo", then "<= hi".
  Range between(double lo, double hi) const { return ge(lo).le(hi); }
  /// The last bound as written (e.g. "pi/2" for M_PI / 2).
  Range as(std::string_view shown) const {
    Range r = *this;
    r.bounds.back().shown = shown;
    return r;
  }
  /// What the last bound protects, appended to it in messages and docs.
  Range because(std::string_view why) const {
    Range r = *this;
    r.bounds.back().why = why;
    return r;
  }
  /// A float that may be infinite (the bounds still reject NaN).
  Range orInfinite() const {
    Range r = *this;
    r.finite = false;
    return r;
  }

 private:
  Range with(Bound b) const {
    Range r = *this;
    r.bounds.push_back(b);
    return r;
  }
};

inline Range finite() { return {}; }
inline Range gt(double v) { return Range{}.gt(v); }
inline Range ge(double v) { return Range{}.ge(v); }
inline Range within(double lo, double hi) { return Range{}.within(lo, hi); }
inline Range between(double lo, double hi) { return Range{}.between(lo, hi); }
inline Range plainName() {
  Range r;
  r.plainName = true;
  return r;
}

/// Array sizes that are the model's: its number of states, inputs, disturbances.
inline constexpr Eigen::Index kNx = -1, kNu = -2, kNw = -3;

/// One key of a TOML table.
struct Key {
  std::string_view name;
  Binding field;
  Eigen::Index entries = 0;  ///< arrays: the number of entries, or kNx, kNu, kNw (the model's)
  Range range = {};          ///< checked for this key alone, before the cross-key checks
  std::string_view unit = {};
  std::string_view doc = {};  ///< the "meaning" column of docs/config.md
  /// Constraints that involve other keys, for the docs' "valid range" column only: they are
  /// checked by explicit code in validateScenario.
  std::string also = {};
  /// A [model] key that sizes the disturbance set: how its entries change when W = E(q_w, Q_w)
  /// becomes E(q_w, s Q_w), so that the scenario doctor can scale any model's W (docs/doctor.md).
  /// HalfWidth: semi-axes, times sqrt(s); Shape: entries of Q_w, times s.
  enum class WScale : std::uint8_t { None, HalfWidth, Shape } scalesW = WScale::None;
  /// A setting that shapes a run's result: `tubempc run` writes it to summary.json's settings
  /// block, which the report's settings table shows (summarySettings, config_keys.hpp).
  bool summary = false;
};

/// One TOML table: "" is the top level, "tube.braking" a sub-table of [tube].
struct Table {
  std::string_view name;
  std::vector<Key> keys;
};

/// The model-independent keys, table by table in the order of toToml and docs/config.md
/// (src/scenario/config_keys.cpp); the [model] table holds only `name`.
const std::vector<Table>& commonDefinitions();

/// Every key of a scenario for `model`: the common ones with the model's parameters appended
/// to [model] (its entry's keys). Throws InvalidInput for an unknown model.
const std::vector<Table>& definitions(std::string_view model);

/// `tables`, after checking that they are well-formed: tables and keys named once, each key
/// bound to its own member, ranges that fit the key's type, `entries` exactly for arrays.
/// Throws std::logic_error (a programming error) otherwise.
std::vector<Table> checkedDefinitions(std::vector<Table> tables);

/// Reads the TOML text into the default scenario of its model.name (keys absent keep their
/// default): wrong types, floats for integer keys, unknown keys and tables are errors. No range
/// checks.
ScenarioConfig readKeys(std::string_view toml, const std::string& source);

/// The range check of every key, in definition order (the first offending value throws).
void checkKeys(const ScenarioConfig& c, const std::string& source);

/// Every key of `c` as TOML, table by table.
std::string writeKeys(const ScenarioConfig& c);

// Shared by the cross-key checks.

/// Shortest text that parses back to exactly v.
std::string fmt(double v);
/// Throws InvalidInput "<source>: <key>: <msg>".
[[noreturn]] void fail(const std::string& source, const std::string& key, const std::string& msg);

}  // namespace tubempc::keys
