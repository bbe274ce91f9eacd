// report.md of `tubempc run`, from the summary alone (so that it can be re-made from a saved
// summary.json). Every lookup tolerates a missing key: a disabled controller has no column,
// and a value a run did not produce prints as "-".
#include "tubempc/app/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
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

void scenarioSection(std::ostream& o, const json& s) {
  o << "## Scenario\n\n";
  header(o, {"item", "value"});
  auto get = [&](const char* k, const char* unit) {
    double v;
    if (number(find(s, {k}), v)) return fmtNumber(v) + unit;
    if (const json* j = find(s, {k})) return scalar(*j);
    return std::string(kNone);
  };
  row(o, {"scenario", get("scenario", "")});
  row(o, {"runs", get("runs", "")});
  row(o, {"seed", get("seed", "")});
  row(o, {"duration", get("duration", " s")});
  const std::string wall = get("wall", " m");
  row(o, {"wall", wall == kNone ? wall : "x1 <= " + wall});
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

void outcomeSection(std::ostream& o, const std::vector<Controller>& ctl) {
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
  const Metric metrics[] = {
      {"runs that crossed the wall", "violating_runs"},
      {"max violation of the wall (m)", "max_violation"},
      {"max x1 (m)", "max_x1"},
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
      {"fine steps after every tube expired", "expired_steps"},
      {"RTI failures", "rti_failures"},
      {"samples with an active slack (soft wall cut into)", "softened_samples"},
      {"relaxed QPs (infeasible, solved relaxed)", "relaxed_qps"},
      {"max slack (m)", "max_slack"},
      {"final position error, median (m)", "final_position_error", "median"},
      {"final position error, max (m)", "final_position_error", "max"},
  };
  for (const auto& m : metrics) {
    std::vector<std::string> r{m.label};
    for (const auto& c : ctl) {
      const json* j = m.sub ? find(*c.data, {m.key, m.sub}) : find(*c.data, {m.key});
      double v;
      r.push_back(number(j, v) ? fmtNumber(v) : j && !j->is_null() ? scalar(*j) : kNone);
    }
    row(o, r);
  }
  o << "\n";
}

// What the certainty-equivalent controller did with its state constraint, and what its
// soft-constraint weight trades (docs/run.md, "The certainty-equivalent baseline").
void ceSection(std::ostream& o, const json& s) {
  const json* ce = find(s, {"ce"});
  if (!ce || !ce->is_object()) return;
  o << "## The certainty-equivalent baseline\n\n";
  auto get = [&](std::initializer_list<const char*> path) -> std::string {
    double v;
    const json* j = find(*ce, path);
    return number(j, v) ? fmtNumber(v) : j && !j->is_null() ? scalar(*j) : kNone;
  };
  const json* w = find(s, {"settings", "ce", "soft_weight"});
  double wv;
  const bool soft = number(w, wv) && wv > 0;
  if (soft)
    o << "State constraints are soft: exact L1 slacks with weight `ce.soft_weight` = "
      << fmtNumber(wv)
      << " per metre of excess and second. Where the hard problem is feasible and the weight "
         "exceeds its multipliers, the solution is the hard one; where it is infeasible, the "
         "QP stays feasible and trades excess against tracking. ";
  else
    o << "State constraints are hard (`ce.soft_weight` = 0 or inf): an infeasible QP is "
         "solved relaxed to what the zero step achieves, which forbids any step that "
         "increases a violation (braking while past the wall included). ";
  o << "Samples whose plan cuts into the wall: " << get({"softened_samples"}) << " of "
    << get({"samples"}) << " (nominal run " << get({"nominal", "softened_samples"}) << " of "
    << get({"nominal", "samples"}) << "); relaxed QPs: " << get({"relaxed_qps"}) << " (nominal "
    << get({"nominal", "relaxed_qps"}) << "). Final position error: median "
    << get({"final_position_error", "median"}) << " m, max " << get({"final_position_error", "max"})
    << " m, nominal " << get({"nominal", "final_position_error"}) << " m.\n\n"
    << "The weight trades excess against tracking: a small weight lets the controller cut "
       "into the wall when tracking pulls it there; a large one makes it brake, and return "
       "once past the wall, at saturated inputs, like the hard constraint where that is "
       "feasible. With a short horizon and no terminal cost a large weight overshoots on the "
       "way back and can start an oscillation that crosses the wall again (docs/run.md, "
       "\"The certainty-equivalent baseline\", measures it on the default scenario).\n\n";
}

// How the tube controller's tubes were handed over after the computation delay, and what
// carried the plant when none was (docs/handover.md).
void tubeSection(std::ostream& o, const json& s) {
  const json* t = find(s, {"tube"});
  if (!t || !t->is_object()) return;
  auto get = [&](const json& from, std::initializer_list<const char*> path) -> std::string {
    double v;
    const json* j = find(from, path);
    return number(j, v) ? fmtNumber(v) : j && !j->is_null() ? scalar(*j) : kNone;
  };
  o << "## The tube controller under computation delay\n\n"
    << "Each tube is planned from the measurement at t and handed over at t + `tube.delay` = "
    << get(s, {"settings", "tube", "delay"})
    << " s from an initial set that holds the state there by construction (`tube.handover` = "
    << get(s, {"settings", "tube", "handover"})
    << "; docs/handover.md). Initial sets: " << get(*t, {"handover", "fuse"}) << " fused, "
    << get(*t, {"handover", "enclose"}) << " motion enclosures, "
    << get(*t, {"handover", "inherit"}) << " inherited cross-sections, "
    << get(*t, {"handover", "no_set"}) << " samples without one; the guard at hand-over rejected "
    << get(*t, {"handover", "rejects"})
    << ". Every published tube carries its certified backup tail; the plant ran on a tail for "
    << get(*t, {"tail_steps"}) << " fine steps and past every tube for "
    << get(*t, {"expired_steps"}) << ". Certification failures by cause: ";
  const json* c = find(*t, {"certification_failures_by_cause"});
  bool first = true;
  if (c && c->is_object())
    for (const auto& [k, v] : c->items()) {
      o << (first ? "" : ", ") << k << " " << scalar(v);
      first = false;
    }
  o << " (" << get(*t, {"certification_failures_in_tail"}) << " of them in the tail).\n\n";
  const std::string ts = get(s, {"settings", "tube", "terminal_set"});
  o << "Terminal containment in the robust invariant set at the target (`tube.terminal_set`, "
       "docs/invariant.md): "
    << (ts == "hard"   ? "**hard**, a terminal constraint of every tube OCP."
        : ts == "soft" ? "**soft**, a penalty of weight " +
                             get(s, {"settings", "tube", "terminal_set_weight"}) +
                             " on its excess: tubes may end outside the set."
                       : "**none**: the tubes end wherever the horizon does; the backup tail "
                         "carries the plant after it.")
    << "\n\n";
}

void timingSection(std::ostream& o, const json& s) {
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
       "rebuilt ACADO ran on a 2.6 GHz Xeon (gcc 12, -O3 -march=native).\n\n";
}

void figuresSection(std::ostream& o, const json& s, const std::vector<Controller>& ctl) {
  o << "## Figures\n\n";
  auto caption = [](const std::string& f) -> std::string {
    if (f == "fig2_ce.png")
      return "Fig. 2: certainty-equivalent MPC, nominal (thick) and disturbed trajectories in "
             "(t, x1, x3), with the wall x1 = wall.";
    if (f == "fig3_initial_tube.png")
      return "Fig. 3: the initial suboptimal tube from x0, projected on (t, x1, x3).";
    if (f == "fig4_tube_mpc.png")
      return "Fig. 4: tube MPC, disturbed trajectories and tubes published in the nominal run.";
    if (f == "x1_wall.png")
      return "x1(t) of every run of both controllers against the wall, with the nominal tube's "
             "band q1 +- sqrt(Q11).";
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
        return " (here " + fmtNumber(v) + " of " + fmtNumber(n) + ")";
      return " (here " + fmtNumber(v) + ")";
    }
    return "";
  };
  o << "What to look for: under disturbances the certainty-equivalent controller crosses the wall"
    << count("ce", "violating_runs")
    << ", while tube MPC keeps every disturbed trajectory inside its tube and the tube behind the "
       "wall"
    << count("tube", "violating_runs") << ", as in the paper's Figs. 2 and 4.\n";
}

}  // namespace

void writeReport(const json& summary, const std::string& dir) {
  std::vector<Controller> ctl;
  for (const auto& [key, title] : kControllers)
    if (const json* j = find(summary, {key}); j && j->is_object()) ctl.push_back({key, title, j});

  std::ostringstream o;
  std::string scenario = kNone;
  if (const json* j = find(summary, {"scenario"})) scenario = scalar(*j);
  o << "# tubempc run: " << scenario << "\n\n";
  scenarioSection(o, summary);
  outcomeSection(o, ctl);
  tubeSection(o, summary);
  ceSection(o, summary);
  timingSection(o, summary);
  figuresSection(o, summary, ctl);

  const std::string path = (dir.empty() ? std::string(".") : dir) + "/report.md";
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw InvalidInput("report: cannot write " + path);
  f << o.str();
  f.close();
  if (!f) throw InvalidInput("report: cannot write " + path);
}

}  // namespace tubempc::app
