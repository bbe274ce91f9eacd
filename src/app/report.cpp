// report.md of `tubempc run`, from the summary alone (so that it can be re-made from a saved
// summary.json). Every lookup tolerates a missing key: a disabled controller has no column,
// and a value a run did not produce prints as "-". Nothing here knows the model: its name, the
// state names and units, the constraint rows and the time unit come from the summary's "model"
// block (docs: the summary schema); a summary without one (an older run) still gets a report,
// with "-" or the CSV column names (x1, x2, ..) where the block would have named things.
#include "tubempc/app/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tubempc/core/error.hpp"

namespace tubempc::app {

namespace {
using nlohmann::json;

constexpr const char* kNone = "-";
constexpr std::pair<const char*, const char*> kControllers[] = {{"ce", "certainty-equivalent"},
                                                                {"tube", "tube"}};

/// j[path[0]][path[1]].. or nullptr when any step is missing.
const json* find(const json& j, std::initializer_list<const char*> path) {
  const json* p = &j;
  for (const char* k : path) {
    if (!p->is_object()) return nullptr;
    const auto it = p->find(k);
    if (it == p->end()) return nullptr;
    p = &*it;
  }
  return p;
}

bool number(const json* j, double& out) {
  if (!j || !j->is_number()) return false;
  out = j->get<double>();
  return std::isfinite(out);
}

std::string printf1(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

/// Counts print as integers, everything else with 4 significant digits.
std::string fmtNumber(double v) {
  if (v == 0) v = 0;  // -0 prints as 0
  if (v == std::round(v) && std::abs(v) < 1e15) return printf1("%.0f", v);
  return printf1("%.4g", v);
}

/// A duration in microseconds with the unit that keeps it between 1 and 1000.
std::string fmtMicros(double us) {
  const double a = std::abs(us);
  if (a >= 999.5e3) return printf1(a >= 999.5e6 ? "%.0f s" : "%.3g s", us * 1e-6);
  if (a >= 999.5) return printf1("%.3g ms", us * 1e-3);
  if (a > 0 && a < 0.9995) return printf1("%.3g ns", us * 1e3);
  return printf1("%.3g us", us);
}

std::string escapeCell(std::string s) {
  std::string out;
  for (char c : s) {
    if (c == '|') out += '\\';
    if (c == '\n') c = ' ';
    out += c;
  }
  return out;
}

/// Text for a sentence (not a table cell): on one line, '|' as it is.
std::string prose(std::string s) {
  std::replace(s.begin(), s.end(), '\n', ' ');
  return s;
}

std::string scalar(const json& v) {
  if (v.is_string()) return escapeCell(v.get<std::string>());
  double d;
  if (number(&v, d)) return fmtNumber(d);
  if (v.is_null()) return kNone;
  return escapeCell(v.dump());
}

/// Nested settings become dotted keys ("terminal.braking"); arrays stay one value.
void flatten(const json& j, const std::string& prefix,
             std::vector<std::pair<std::string, std::string>>& out) {
  if (j.is_object() && !j.empty()) {
    for (const auto& [k, v] : j.items()) flatten(v, prefix.empty() ? k : prefix + "." + k, out);
  } else {
    out.emplace_back(prefix, scalar(j));
  }
}

void row(std::ostream& o, const std::vector<std::string>& cells) {
  o << "|";
  for (const auto& c : cells) o << " " << c << " |";
  o << "\n";
}

void header(std::ostream& o, const std::vector<std::string>& cells) {
  row(o, cells);
  o << "|";
  for (std::size_t i = 0; i < cells.size(); ++i) o << " --- |";
  o << "\n";
}

struct Controller {
  const char* key;
  const char* title;
  const json* data;
};

/// A numeric value, the non-numeric one as it is, or "-".
std::string value(const json* j) {
  double v;
  return number(j, v) ? fmtNumber(v) : j && !j->is_null() ? scalar(*j) : kNone;
}

/// "v unit", or v alone when it is "-" or the unit is unknown.
std::string withUnit(const std::string& v, const std::string& unit) {
  return v == kNone || unit.empty() ? v : v + " " + unit;
}

std::string stringAt(const json& j, const char* key) {
  const json* v = find(j, {key});
  return v && v->is_string() ? v->get<std::string>() : std::string();
}

/// The summary's "model" block, read leniently: whatever is missing stays empty.
struct Model {
  bool known = false;  // there is a "model" object
  std::string name;
  std::string timeUnit;
  std::vector<std::string> stateNames, stateUnits;
  std::vector<std::string> inputNames, inputUnits;
  bool constraintsKnown = false;         // "constraints" is an array
  std::vector<std::string> constraints;  // the rows' text ("" when a row has none)
  const json* weighted = nullptr;        // "weighted_states" when an array
  const json* plot = nullptr;            // "plot_states" when an array
  bool paperModel = false;               // "paper_model": the paper's figures are its own

  explicit Model(const json& s) {
    const json* m = find(s, {"model"});
    if (!m || !m->is_object()) return;
    known = true;
    name = stringAt(*m, "name");
    timeUnit = stringAt(*m, "time_unit");
    const json* pm = find(*m, {"paper_model"});
    paperModel = pm && pm->is_boolean() && pm->get<bool>();
    auto named = [&](const char* key, std::vector<std::string>& names,
                     std::vector<std::string>& units) {
      const json* a = find(*m, {key});
      if (!a || !a->is_array()) return;
      for (const auto& e : *a) {
        names.push_back(stringAt(e, "name"));
        units.push_back(stringAt(e, "unit"));
      }
    };
    named("states", stateNames, stateUnits);
    named("inputs", inputNames, inputUnits);
    if (const json* c = find(*m, {"constraints"}); c && c->is_array()) {
      constraintsKnown = true;
      for (const auto& e : *c) constraints.push_back(stringAt(e, "text"));
    }
    if (const json* w = find(*m, {"weighted_states"}); w && w->is_array()) weighted = w;
    if (const json* p = find(*m, {"plot_states"}); p && p->is_array()) plot = p;
  }

  /// The index a JSON value names, or -1.
  static long index(const json& i) {
    return i.is_number_integer() && i.get<long>() >= 0 ? i.get<long>() : -1;
  }
  /// State i's name; the CSV column (x1, x2, ..) when the model does not name it.
  std::string state(long i) const {
    if (i < 0) return kNone;
    const auto k = static_cast<std::size_t>(i);
    if (k < stateNames.size() && !stateNames[k].empty()) return stateNames[k];
    if (!stateNames.empty() && k >= stateNames.size()) return kNone;  // no such state
    return "x" + std::to_string(i + 1);
  }
  std::string stateUnit(long i) const {
    const auto k = static_cast<std::size_t>(i);
    return i >= 0 && k < stateUnits.size() ? stateUnits[k] : std::string();
  }
  /// "name [unit]", or the name alone.
  std::string stateWithUnit(long i) const {
    const std::string u = stateUnit(i);
    return u.empty() ? state(i) : state(i) + " [" + u + "]";
  }
  /// Constraint row k's text as code, or "constraint k+1" when the model does not give it.
  /// `cell`: escaped for a table cell.
  std::string constraint(std::size_t k, bool cell) const {
    if (k < constraints.size() && !constraints[k].empty())
      return "`" + (cell ? escapeCell(constraints[k]) : prose(constraints[k])) + "`";
    return "constraint " + std::to_string(k + 1);
  }
  /// "p_x, p_y, p_z" of the weighted states, or "the weighted states".
  std::string weightedNames() const {
    if (!weighted || weighted->empty()) return "the weighted states";
    std::string out;
    for (const auto& i : *weighted) out += (out.empty() ? "" : ", ") + state(index(i));
    return out;
  }
  /// The weighted states' common unit, "" when they have none or differ.
  std::string weightedUnit() const {
    if (!weighted || weighted->empty()) return "";
    const std::string u = stateUnit(index(weighted->front()));
    for (const auto& i : *weighted)
      if (stateUnit(index(i)) != u) return "";
    return u;
  }
  /// "(t [s], p_x [m], p_z [m])": the axes of the 3-D figures.
  std::string plotAxes() const {
    std::string out = "(t" + (timeUnit.empty() ? "" : " [" + timeUnit + "]");
    for (std::size_t k = 0; k < 2; ++k)
      out += ", " + (plot && k < plot->size() ? stateWithUnit(index((*plot)[k])) : kNone);
    return out + ")";
  }
  /// "name [unit], .." of the states or inputs, or "-".
  static std::string list(const std::vector<std::string>& names,
                          const std::vector<std::string>& units, char prefix) {
    std::string out;
    for (std::size_t k = 0; k < names.size(); ++k) {
      out += out.empty() ? "" : ", ";
      out += names[k].empty() ? prefix + std::to_string(k + 1) : names[k];
      if (!units[k].empty()) out += " [" + units[k] + "]";
    }
    return out.empty() ? std::string(kNone) : out;
  }
};

/// How many constraint rows to report: the model's, or the longest constraint_max recorded.
std::size_t constraintCount(const Model& m, const std::vector<Controller>& ctl) {
  std::size_t n = m.constraints.size();
  for (const auto& c : ctl)
    if (const json* v = find(*c.data, {"constraint_max"}); v && v->is_array())
      n = std::max(n, v->size());
  return n;
}

/// The closest approach to constraint row k, -constraint_max[k] (negative: crossed), from
/// "constraint_max" of `from`.
std::string closestApproach(const json& from, std::size_t k) {
  const json* v = find(from, {"constraint_max"});
  if (!v || !v->is_array() || k >= v->size()) return kNone;
  double d;
  if (number(&(*v)[k], d)) return fmtNumber(-d);
  return value(&(*v)[k]);
}

void scenarioSection(std::ostream& o, const json& s, const Model& m) {
  o << "## Scenario\n\n";
  header(o, {"item", "value"});
  auto get = [&](const char* k, const std::string& unit = "") {
    double v;
    if (number(find(s, {k}), v)) return withUnit(fmtNumber(v), unit);
    return value(find(s, {k}));
  };
  row(o, {"scenario", get("scenario")});
  row(o, {"model", m.name.empty() ? kNone : escapeCell(m.name)});
  row(o, {"runs", get("runs")});
  row(o, {"seed", get("seed")});
  row(o, {"duration", get("duration", m.timeUnit)});
  if (m.known) {
    row(o, {"states", escapeCell(Model::list(m.stateNames, m.stateUnits, 'x'))});
    row(o, {"inputs", escapeCell(Model::list(m.inputNames, m.inputUnits, 'u'))});
  }
  // One row per constraint row C_k^T x <= c_k, as the model writes it.
  if (!m.constraintsKnown)
    row(o, {"state constraints", kNone});
  else if (m.constraints.empty())
    row(o, {"state constraints", "none"});
  for (std::size_t k = 0; k < m.constraints.size(); ++k)
    row(o, {"state constraint " + std::to_string(k + 1), m.constraint(k, true)});
  o << "\n### Settings\n\n";

  std::vector<std::string> cols;
  std::vector<std::vector<std::pair<std::string, std::string>>> values;
  for (const auto& [key, title] : kControllers) {
    const json* j = find(s, {"settings", key});
    if (!j) continue;
    cols.push_back(title);
    values.emplace_back();
    flatten(*j, "", values.back());
  }
  if (cols.empty()) {
    o << "No settings recorded.\n\n";
    return;
  }
  std::vector<std::string> keys;  // the union, in order of first appearance
  for (const auto& v : values)
    for (const auto& [k, _] : v)
      if (std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);
  std::vector<std::string> h{"setting"};
  h.insert(h.end(), cols.begin(), cols.end());
  header(o, h);
  for (const auto& k : keys) {
    std::vector<std::string> r{k.empty() ? std::string("(value)") : escapeCell(k)};
    for (const auto& v : values) {
      std::string cell = kNone;
      for (const auto& [vk, vv] : v)
        if (vk == k) cell = vv;
      r.push_back(cell);
    }
    row(o, r);
  }
  o << "\n";
}

void outcomeSection(std::ostream& o, const std::vector<Controller>& ctl, const Model& m) {
  o << "## Outcome\n\n";
  if (ctl.empty()) {
    o << "No controller was run.\n\n";
    return;
  }
  std::vector<std::string> h{"metric"};
  for (const auto& c : ctl) h.push_back(c.title);
  header(o, h);
  struct Metric {
    const char* label;
    const char* key;
    const char* sub = nullptr;
  };
  auto metricRow = [&](const Metric& mt) {
    std::vector<std::string> r{mt.label};
    for (const auto& c : ctl)
      r.push_back(value(mt.sub ? find(*c.data, {mt.key, mt.sub}) : find(*c.data, {mt.key})));
    row(o, r);
  };
  metricRow({"runs that crossed a state constraint", "violating_runs"});
  metricRow({"max violation (constraint units)", "max_violation"});
  const std::size_t nc = constraintCount(m, ctl);
  for (std::size_t k = 0; k < nc; ++k) {
    std::vector<std::string> r{"closest approach to " + m.constraint(k, true)};
    for (const auto& c : ctl) r.push_back(closestApproach(*c.data, k));
    row(o, r);
  }
  const Metric metrics[] = {
      {"tube exits", "tube_exits"},
      {"max tube ratio (x-q)' Q^-1 (x-q)", "max_tube_ratio"},
      {"tube exit tolerance", "exit_tol"},
      {"input-bound violations", "input_bound_violations"},
      {"fallbacks", "fallbacks"},
      {"certification failures", "certification_failures"},
      {"  of which in the backup tail", "certification_failures_in_tail"},
      {"hand-over guard rejects (state outside the new tube)", "handover", "rejects"},
      {"samples without a hand-over set", "handover", "no_set"},
      {"fine steps on a backup tail", "tail_steps"},
      {"published tubes ending in the invariant set", "tubes_ending_in_terminal_set"},
      {"fine steps in the invariant set after a tube", "terminal_set_steps"},
      {"fine steps after every tube expired", "expired_steps"},
      {"RTI failures", "rti_failures"},
      {"samples with an active slack (soft state constraint cut into)", "softened_samples"},
      {"relaxed QPs (infeasible, solved relaxed)", "relaxed_qps"},
      {"max slack (constraint units)", "max_slack"},
  };
  for (const auto& metric : metrics) metricRow(metric);
  // The final error over the weighted states, in their unit when they share one.
  const std::string unit = m.weightedUnit();
  std::vector<std::string> r{"final error in " + escapeCell(m.weightedNames()) +
                             (unit.empty() ? "" : " (" + escapeCell(unit) + ")") +
                             ", median / max"};
  for (const auto& c : ctl) {
    const std::string med = value(find(*c.data, {"final_error", "median"}));
    const std::string max = value(find(*c.data, {"final_error", "max"}));
    r.push_back(med == kNone && max == kNone ? kNone : med + " / " + max);
  }
  row(o, r);
  o << "\n";
  if (nc > 0)
    o << "The closest approach to a constraint row C_k^T x <= c_k is c_k - max C_k^T x over the "
         "disturbed runs and all time, in the row's units: negative where a run crossed it.\n\n";
}

// What the certainty-equivalent controller did with its state constraints, and what its
// soft-constraint weight trades (docs/run.md, "The certainty-equivalent baseline").
void ceSection(std::ostream& o, const json& s, const Model& m) {
  const json* ce = find(s, {"ce"});
  if (!ce || !ce->is_object()) return;
  o << "## The certainty-equivalent baseline\n\n";
  auto get = [&](std::initializer_list<const char*> path) { return value(find(*ce, path)); };
  const json* w = find(s, {"settings", "ce", "soft_weight"});
  double wv;
  const bool soft = number(w, wv) && wv > 0;
  if (soft)
    o << "State constraints are soft: exact L1 slacks with weight `ce.soft_weight` = "
      << fmtNumber(wv) << " per unit of excess and of time"
      << (m.timeUnit.empty() ? std::string() : " (" + prose(m.timeUnit) + ")")
      << ". Where the hard problem is feasible and the weight "
         "exceeds its multipliers, the solution is the hard one; where it is infeasible, the "
         "QP stays feasible and trades excess against tracking. ";
  else
    o << "State constraints are hard (`ce.soft_weight` = 0 or inf): an infeasible QP is "
         "solved relaxed to what the zero step achieves, which forbids any step that "
         "increases a violation (even one that only slows a violation that is still "
         "growing). ";
  const std::string unit = prose(m.weightedUnit());
  o << "Samples whose plan cuts into a state constraint: " << get({"softened_samples"}) << " of "
    << get({"samples"}) << " (nominal run " << get({"nominal", "softened_samples"}) << " of "
    << get({"nominal", "samples"}) << "); relaxed QPs: " << get({"relaxed_qps"}) << " (nominal "
    << get({"nominal", "relaxed_qps"}) << "). Final error in " << prose(m.weightedNames())
    << ": median " << withUnit(get({"final_error", "median"}), unit) << ", max "
    << withUnit(get({"final_error", "max"}), unit) << ", nominal "
    << withUnit(get({"nominal", "final_error"}), unit) << ".";
  // The closest approach to each constraint row, disturbed runs and nominal run.
  const std::size_t nc = constraintCount(m, {{"ce", "", ce}});
  const json* nominal = find(*ce, {"nominal"});
  for (std::size_t k = 0; k < nc; ++k) {
    o << (k == 0 ? " Closest approach to " : "; to ") << m.constraint(k, false) << ": "
      << closestApproach(*ce, k) << " (nominal run "
      << (nominal ? closestApproach(*nominal, k) : std::string(kNone)) << ")"
      << (k + 1 == nc ? "." : "");
  }
  o << "\n\n"
    << "The weight trades excess against tracking: a small weight lets the controller cut "
       "into a state constraint when tracking pulls it there; a large one makes it turn back "
       "once past the constraint, at saturated inputs, like the hard constraint where that is "
       "feasible. With a short horizon and no terminal cost a large weight can overshoot on the "
       "way back and start an oscillation that crosses the constraint again (docs/run.md, "
       "\"The certainty-equivalent baseline\", measures it on the quadrotor's default "
       "scenario).\n\n";
}

// How the tube controller's tubes were handed over after the computation delay, and what
// carried the plant when none was (docs/handover.md).
void tubeSection(std::ostream& o, const json& s, const Model& m) {
  const json* t = find(s, {"tube"});
  if (!t || !t->is_object()) return;
  auto get = [&](const json& from, std::initializer_list<const char*> path) {
    return value(find(from, path));
  };
  o << "## The tube controller under computation delay\n\n"
    << "Each tube is planned from the measurement at t and handed over at t + `tube.delay` = "
    << withUnit(get(s, {"settings", "tube", "delay"}), prose(m.timeUnit))
    << " from an initial set that holds the state there by construction (`tube.handover` = "
    << get(s, {"settings", "tube", "handover"})
    << "; docs/handover.md). Initial sets: " << get(*t, {"handover", "fuse"}) << " fused, "
    << get(*t, {"handover", "enclose"}) << " motion enclosures, "
    << get(*t, {"handover", "inherit"}) << " inherited cross-sections, "
    << get(*t, {"handover", "no_set"}) << " samples without one; the guard at hand-over rejected "
    << get(*t, {"handover", "rejects"})
    << ". Every published tube carries its certified backup tail; the plant ran on a tail for "
    << get(*t, {"tail_steps"}) << " fine steps, in the invariant set after a tube for "
    << get(*t, {"terminal_set_steps"}) << " (" << get(*t, {"tubes_ending_in_terminal_set"})
    << " published tubes ended inside it, docs/invariant.md) and past every tube for "
    << get(*t, {"expired_steps"}) << ". Certification failures by cause: ";
  const json* c = find(*t, {"certification_failures_by_cause"});
  bool first = true;
  if (c && c->is_object())
    for (const auto& [k, v] : c->items()) {
      o << (first ? "" : ", ") << k << " " << scalar(v);
      first = false;
    }
  if (first) o << kNone;
  o << " (" << get(*t, {"certification_failures_in_tail"}) << " of them in the tail).\n\n";
  const std::string ts = get(s, {"settings", "tube", "terminal_set"});
  o << "Terminal containment in the robust invariant set at the target (`tube.terminal_set`, "
       "docs/invariant.md): "
    << (ts == "hard"   ? "**hard**, a terminal constraint of every tube OCP."
        : ts == "soft" ? "**soft**, a penalty of weight " +
                             get(s, {"settings", "tube", "terminal_set_weight"}) +
                             " on its excess: tubes may end outside the set."
        : ts == "backup"
            ? "**backup** only: no OCP term; a tube that ends inside the set carries it as "
              "its endless backup."
            : "**none**: the tubes end wherever the horizon does; the backup tail "
              "carries the plant after it.")
    << "\n\n";
}

void timingSection(std::ostream& o, const json& s, const Model& m) {
  o << "## Timing (Table II)\n\n";
  const json* ce = find(s, {"ce"});
  const json* tube = find(s, {"tube"});
  auto us = [](const json* c, std::initializer_list<const char*> path, double scale = 1) {
    double v;
    if (c && number(find(*c, path), v)) return fmtMicros(v * scale);
    return std::string(kNone);
  };
  header(o, {"phase", "this machine (CE)", "this machine (tube)", "paper (ACADO, 1.7 GHz)",
             "ACADO rebuilt on a machine like ours"});
  row(o, {"total RTI, median", us(ce, {"rti_us", "median"}), us(tube, {"rti_us", "median"}),
          "CE 159 us (mean), tube 81.6 ms",
          "CE 19 us (preparation 12 us + feedback 7 us), tube 4.9 ms"});
  row(o, {"total RTI, p99", us(ce, {"rti_us", "p99"}), us(tube, {"rti_us", "p99"}), kNone, kNone});
  row(o, {"total RTI, max", us(ce, {"rti_us", "max"}), us(tube, {"rti_us", "max"}), kNone, kNone});
  row(o, {"integration and sensitivities", us(ce, {"phases_us", "integration"}),
          us(tube, {"phases_us", "integration"}), "tube 77.3 ms", "tube 1.9 ms"});
  row(o, {"condensing", us(ce, {"phases_us", "condensing"}), us(tube, {"phases_us", "condensing"}),
          "tube 3.6 ms", "tube 1.9 ms"});
  row(o, {"QP", us(ce, {"phases_us", "qp"}), us(tube, {"phases_us", "qp"}), "tube 0.6 ms (qpOASES)",
          "tube 0.8 ms (qpOASES, 12 iterations)"});
  row(o, {"other", us(ce, {"phases_us", "other"}), us(tube, {"phases_us", "other"}), kNone, kNone});
  row(o, {"feedback phase, median", us(ce, {"feedback_us", "median"}),
          us(tube, {"feedback_us", "median"}), kNone, "CE 7 us, tube 0.87 ms"});
  row(o, {"feedback phase, p99", us(ce, {"feedback_us", "p99"}), us(tube, {"feedback_us", "p99"}),
          kNone, kNone});
  row(o, {"feedback law mu, median", kNone, us(tube, {"feedback_law_ns", "median"}, 1e-3), "20 us",
          kNone});
  row(o, {"feedback law mu, p99", kNone, us(tube, {"feedback_law_ns", "p99"}, 1e-3), kNone, kNone});
  o << "\nPhases are medians over all RTIs of the run, so they need not add up to the median "
       "total. The paper used ACADO code generation with qpOASES (gcc 4.8, 1.7 GHz); the "
       "rebuilt ACADO ran on a 2.6 GHz Xeon (gcc 12, -O3 -march=native).";
  if (m.known && !m.paperModel)
    o << " Both reference columns are for the paper's quadrotor, not for this run's model ("
      << prose(m.name) << ").";
  o << "\n\n";
}

void figuresSection(std::ostream& o, const json& s, const std::vector<Controller>& ctl,
                    const Model& m) {
  o << "## Figures\n\n";
  const std::string axes = prose(m.plotAxes());
  auto caption = [&](const std::string& f) -> std::string {
    if (f == "fig2_ce.png")
      return "Fig. 2: certainty-equivalent MPC, nominal (thick) and disturbed trajectories in " +
             axes + ".";
    if (f == "fig3_initial_tube.png")
      return "Fig. 3: the initial suboptimal tube from x0, projected on " + axes + ".";
    if (f == "fig4_tube_mpc.png")
      return "Fig. 4: tube MPC, disturbed trajectories and tubes published in the nominal run, "
             "in " +
             axes + ".";
    if (f == "constraints.png") {
      std::string rows;
      for (std::size_t k = 0; k < m.constraints.size(); ++k)
        rows += (k == 0 ? " (" : ", ") + std::string("k = ") + std::to_string(k + 1) + ": " +
                m.constraint(k, false) + (k + 1 == m.constraints.size() ? ")" : "");
      return "g_k(t) = C_k^T x - c_k of every recorded run of both controllers for each state "
             "constraint row k" +
             rows + ", over t" + (m.timeUnit.empty() ? "" : " [" + prose(m.timeUnit) + "]") +
             "; 0 = the constraint, above it a run has crossed it.";
    }
    return f;
  };
  int drawn = 0;
  if (const json* f = find(s, {"figures"}); f && f->is_array()) {
    for (const auto& name : *f) {
      if (!name.is_string()) continue;
      const std::string n = name.get<std::string>();
      o << "![" << n << "](" << n << ")\n\n" << caption(n) << "\n\n";
      ++drawn;
    }
  }
  if (drawn == 0) o << "No figures were drawn.\n\n";
  if (const json* note = find(s, {"figures_note"}); note && !note->is_null())
    o << "Note: " << (note->is_string() ? note->get<std::string>() : note->dump()) << "\n\n";

  // What the reader should see, with this run's numbers where there are some.
  auto count = [&](const char* key, const char* what) -> std::string {
    for (const auto& c : ctl) {
      if (std::string(c.key) != key) continue;
      double v, n;
      if (!number(find(*c.data, {what}), v)) return "";
      if (number(find(s, {"runs"}), n))
        return " (here " + fmtNumber(v) + " of " + fmtNumber(n) + " runs did)";
      return " (here " + fmtNumber(v) + " runs did)";
    }
    return "";
  };
  if (m.constraintsKnown && m.constraints.empty()) {
    o << "What to look for: the model has no state constraints, so what tube MPC adds is that "
         "every disturbed trajectory stays inside its tube and the input bounds hold.\n";
    return;
  }
  o << "What to look for: under disturbances the certainty-equivalent controller may cross a "
       "state constraint"
    << count("ce", "violating_runs")
    << ", while tube MPC must keep every disturbed trajectory inside its tube and every tube "
       "inside the state constraints; any run that crosses one is a failure"
    << count("tube", "violating_runs") << ". The paper's Figs. 2 and 4 show this for its "
    << "quadrotor.\n";
}

// The verdict first: a collapse is never hidden behind the tables that follow it.
void verdictSection(std::ostream& o, const std::vector<Controller>& ctl) {
  bool any = false;
  for (const Controller& c : ctl) {
    const json* h = find(*c.data, {"verdict", "headline"});
    if (!h || !h->is_string()) continue;
    o << (any ? "" : "## Verdict\n\n") << "- " << c.title << ": "
      << (h->get<std::string>() == "held" || h->get<std::string>() == "ok"
              ? h->get<std::string>()
              : "**" + prose(h->get<std::string>()) + "**")
      << "\n";
    any = true;
  }
  if (any) o << "\n";
}

}  // namespace

void writeReport(const json& given, const std::string& dir) {
  // A zero-order run's block ("tube_zero_order") is rendered as the tube controller's.
  json summary = given;
  const bool zeroOrder = summary.contains("tube_zero_order") && !summary.contains("tube");
  if (zeroOrder) {
    summary["tube"] = summary["tube_zero_order"];
    summary.erase("tube_zero_order");
  }
  std::vector<Controller> ctl;
  for (const auto& [key, title] : kControllers)
    if (const json* j = find(summary, {key}); j && j->is_object())
      ctl.push_back(
          {key, zeroOrder && std::string(key) == "tube" ? "tube (zero-order mode)" : title, j});

  std::ostringstream o;
  std::string scenario = kNone;
  if (const json* j = find(summary, {"scenario"})) scenario = scalar(*j);
  o << "# tubempc run: " << scenario << "\n\n";
  const Model model(summary);
  verdictSection(o, ctl);
  scenarioSection(o, summary, model);
  outcomeSection(o, ctl, model);
  tubeSection(o, summary, model);
  ceSection(o, summary, model);
  timingSection(o, summary, model);
  figuresSection(o, summary, ctl, model);

  const std::string path = (dir.empty() ? std::string(".") : dir) + "/report.md";
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw InvalidInput("report: cannot write " + path);
  f << o.str();
  f.close();
  if (!f) throw InvalidInput("report: cannot write " + path);
}

}  // namespace tubempc::app
