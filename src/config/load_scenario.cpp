#include "tubempc/config/load_scenario.hpp"

#include <toml++/toml.h>

#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <sstream>

#include "tubempc/config/quadrotor_from_config.hpp"
#include "tubempc/config/resource_limits.hpp"
#include "tubempc/core/error.hpp"
#include "tubempc/embedded.hpp"
#include "tubempc/model/derivatives.hpp"
#include "tubempc/model/quadrotor_bounder.hpp"

namespace tubempc {

namespace {

// Shortest text that parses back to exactly v (std::to_chars guarantees the round trip).
std::string fmt(double v) {
  std::array<char, 64> buf{};
  const auto res = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), res.ptr);
}

// A computed quotient, to 6 digits ("5e+11", not "499999999999.99994").
std::string approx(double v) {
  std::array<char, 32> buf{};
  std::snprintf(buf.data(), buf.size(), "%.6g", v);
  return buf.data();
}

// As fmt, but always a TOML float token: "3" would read back as an integer.
std::string fmtFloat(double v) {
  std::string s = fmt(v);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // 'n': inf, nan
  return s;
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

[[noreturn]] void fail(const std::string& source, const std::string& key, const std::string& msg) {
  throw InvalidInput(source + ": " + key + ": " + msg);
}

// One TOML table. Every accessor registers its key as known, present or not, so that
// finish() can reject whatever the file has beyond them (typos must not pass silently).
class Section {
 public:
  Section(const toml::table& t, std::string prefix, const std::string& source)
      : t_(t), prefix_(std::move(prefix)), source_(source) {}

  void number(std::string_view key, double& out) {
    const toml::node* n = get(key);
    if (!n) return;
    if (const auto* f = n->as_floating_point())
      out = f->get();
    else if (const auto* i = n->as_integer())
      out = static_cast<double>(i->get());
    else
      fail(source_, path(key), "expected a number (got " + typeName(*n) + ")");
  }

  void integer(std::string_view key, int& out) {
    const auto v = int64(key);
    if (!v) return;
    if (*v < std::numeric_limits<int>::min() || *v > std::numeric_limits<int>::max())
      fail(source_, path(key), "integer out of range (got " + std::to_string(*v) + ")");
    out = static_cast<int>(*v);
  }

  void unsignedInteger(std::string_view key, std::uint64_t& out) {
    const auto v = int64(key);
    if (!v) return;
    if (*v < 0) fail(source_, path(key), "must be >= 0 (got " + std::to_string(*v) + ")");
    out = static_cast<std::uint64_t>(*v);
  }

  void boolean(std::string_view key, bool& out) {
    const toml::node* n = get(key);
    if (!n) return;
    const auto* b = n->as_boolean();
    if (!b) fail(source_, path(key), "expected a boolean (got " + typeName(*n) + ")");
    out = b->get();
  }

  void string(std::string_view key, std::string& out) {
    const toml::node* n = get(key);
    if (!n) return;
    const auto* s = n->as_string();
    if (!s) fail(source_, path(key), "expected a string (got " + typeName(*n) + ")");
    out = s->get();
  }

  void vector(std::string_view key, Eigen::Index size, VecX& out) {
    const toml::node* n = get(key);
    if (!n) return;
    const std::string expected = "expected an array of " + std::to_string(size) + " numbers";
    const auto* a = n->as_array();
    if (!a) fail(source_, path(key), expected + " (got " + typeName(*n) + ")");
    if (static_cast<Eigen::Index>(a->size()) != size)
      fail(source_, path(key), expected + " (got " + std::to_string(a->size()) + " entries)");
    VecX v(size);
    for (Eigen::Index i = 0; i < size; ++i) {
      const toml::node& e = *a->get(static_cast<std::size_t>(i));
      if (const auto* f = e.as_floating_point())
        v(i) = f->get();
      else if (const auto* k = e.as_integer())
        v(i) = static_cast<double>(k->get());
      else
        fail(source_, path(key),
             expected + " (entry " + std::to_string(i) + " is " + typeName(e) + ")");
    }
    out = v;
  }

  /// The sub-table `key`, or nullptr if absent.
  const toml::table* table(std::string_view key) {
    const toml::node* n = get(key);
    if (!n) return nullptr;
    const auto* t = n->as_table();
    if (!t) fail(source_, path(key), "expected a table (got " + typeName(*n) + ")");
    return t;
  }

  std::string path(std::string_view key) const {
    return prefix_.empty() ? std::string(key) : prefix_ + "." + std::string(key);
  }

  void finish() const {
    for (auto&& [k, v] : t_)
      if (!known_.contains(k.str()))
        fail(source_, path(k.str()), v.is_table() ? "unknown table" : "unknown key");
  }

 private:
  const toml::node* get(std::string_view key) {
    known_.emplace(key);
    return t_.get(key);
  }

  std::optional<std::int64_t> int64(std::string_view key) {
    const toml::node* n = get(key);
    if (!n) return std::nullopt;
    if (const auto* i = n->as_integer()) return i->get();
    if (const auto* f = n->as_floating_point())
      fail(source_, path(key), "expected an integer (got " + fmtFloat(f->get()) + ")");
    fail(source_, path(key), "expected an integer (got " + typeName(*n) + ")");
  }

  const toml::table& t_;
  std::string prefix_;
  const std::string& source_;
  std::set<std::string, std::less<>> known_;
};

void readLoop(Section& s, bool& enabled, LoopConfig& c) {
  s.boolean("enabled", enabled);
  s.integer("N", c.N);
  s.integer("steps", c.steps);
  s.number("dt", c.dt);
  s.vector("R", 3, c.Rdiag);
  s.number("period", c.period);
  s.number("delay", c.delay);
  s.integer("iterations", c.iterations);
  s.boolean("shift", c.shift);
}

// Range checks. Each one also rejects NaN and infinities, so that every number is checked
// for finiteness by the check that states its range.
class Checker {
 public:
  explicit Checker(const std::string& source) : source_(source) {}

  [[noreturn]] void fail(const std::string& key, const std::string& msg) const {
    tubempc::fail(source_, key, msg);
  }
  void finite(const std::string& key, double v) const {
    if (!std::isfinite(v)) fail(key, "must be a finite number (got " + fmt(v) + ")");
  }
  void positive(const std::string& key, double v) const {
    finite(key, v);
    if (!(v > 0)) fail(key, "must be > 0 (got " + fmt(v) + ")");
  }
  void nonnegative(const std::string& key, double v) const {
    finite(key, v);
    if (!(v >= 0)) fail(key, "must be >= 0 (got " + fmt(v) + ")");
  }
  void atLeast(const std::string& key, long long v, long long lo) const {
    if (v < lo) fail(key, "must be >= " + std::to_string(lo) + " (got " + std::to_string(v) + ")");
  }
  // lo <= v <= hi; `why` (may be empty) says what the upper limit protects.
  void inRange(const std::string& key, long long v, long long lo, long long hi,
               const std::string& why = "") const {
    atLeast(key, v, lo);
    if (v > hi)
      fail(key, "must be <= " + std::to_string(hi) + (why.empty() ? "" : " (" + why + ")") +
                    " (got " + std::to_string(v) + ")");
  }
  // 0 < v <= hi.
  void positiveAtMost(const std::string& key, double v, double hi) const {
    positive(key, v);
    if (!(v <= hi)) fail(key, "must be <= " + fmt(hi) + " (got " + fmt(v) + ")");
  }
  void size(const std::string& key, const VecX& v, Eigen::Index n) const {
    if (v.size() != n)
      fail(key,
           "expected " + std::to_string(n) + " entries (got " + std::to_string(v.size()) + ")");
  }
  // "key[i]" (indices from 0) names one entry of an array.
  static std::string entry(const std::string& key, Eigen::Index i) {
    return key + "[" + std::to_string(i) + "]";
  }
  void finiteEntries(const std::string& key, const VecX& v, Eigen::Index n) const {
    size(key, v, n);
    for (Eigen::Index i = 0; i < n; ++i) finite(entry(key, i), v(i));
  }
  // v an integer multiple (>= 0) of unit, to a relative 1e-9: 0.2 / 20e-6 is 9999.99... in
  // binary floating point.
  void multiple(const std::string& key, double v, double unit, const std::string& unitKey) const {
    const double r = v / unit;
    if (!(std::abs(r - std::round(r)) <= 1e-9 * std::max(1.0, r)))
      fail(key, "must be an integer multiple of " + unitKey + " = " + fmt(unit) + " (got " +
                    fmt(v) + ")");
  }
  void oneOf(const std::string& key, const std::string& v,
             std::initializer_list<std::string_view> allowed) const {
    std::string list;
    for (std::string_view a : allowed) {
      if (v == a) return;
      list += (list.empty() ? "\"" : ", \"") + std::string(a) + "\"";
    }
    fail(key, "must be one of " + list + " (got \"" + v + "\")");
  }

 private:
  const std::string& source_;
};

void checkLoop(const Checker& c, const std::string& p, const LoopConfig& l, double finePeriod) {
  c.inRange(p + ".N", l.N, 1, limits::kMaxN);
  c.inRange(p + ".steps", l.steps, 1, limits::kMaxSteps);
  c.positive(p + ".dt", l.dt);
  c.finiteEntries(p + ".R", l.Rdiag, 3);
  for (Eigen::Index i = 0; i < 3; ++i) c.nonnegative(Checker::entry(p + ".R", i), l.Rdiag(i));
  c.positive(p + ".period", l.period);
  c.nonnegative(p + ".delay", l.delay);
  if (!(l.delay < l.period))
    c.fail(p + ".delay",
           "must be < " + p + ".period = " + fmt(l.period) + " (got " + fmt(l.delay) + ")");
  c.inRange(p + ".iterations", l.iterations, 1, limits::kMaxIterations,
            "the controller's fixed workspace");
  // The loop runs on the fine grid: MPC updates and their delayed application happen at
  // fine steps only.
  c.multiple(p + ".period", l.period, finePeriod, "sim.fine_period");
  c.multiple(p + ".delay", l.delay, finePeriod, "sim.fine_period");
}

// Bound on |state entries| and |wall| (metres, m/s, rad).
constexpr double kMaxState = 1e6;

// The checks that need the model itself (today: the quadrotor).
void checkModelTask(const Checker& k, const ScenarioConfig& c) {
  const Quadrotor m(quadrotorParams(c.model));
  // The terminal ingredients linearise at (xref, hover input): it must be a steady state.
  if (c.tube.terminalLqr || c.tube.braking.enabled) {
    Vec<Quadrotor::nx> xd;
    evalRhs(m, Vec<Quadrotor::nx>(c.task.xref), m.hoverInput(), m.system().W.q, xd);
    Eigen::Index i = 0;
    xd.cwiseAbs().maxCoeff(&i);
    if (!(xd.norm() <= 1e-9 * (1.0 + c.task.xref.norm())))
      k.fail("task.xref",
             "not an equilibrium of the model with the hover input, which tube.terminal_lqr and "
             "tube.braking.enabled linearise at: x' = f(xref, q_w) + G u_hover has entry " +
                 std::to_string(i) + " = " + fmt(xd(i)) +
                 "; set the velocities, angles and rates xref[3..9] to 0, or disable both");
  }
  // The model has tan(pitch), tan(roll); the tube's bounder is defined for
  // |q_j| + sqrt(Q_jj) <= its limit, and the start tube is E(x0, tube.eps I).
  const QuadrotorBounder bounder(m);
  for (const auto& [j, lim] : bounder.domainLimits()) {
    const double a = std::abs(c.task.x0(j));
    if (!(a < M_PI / 2))
      k.fail(Checker::entry("task.x0", j),
             "an angle must be inside (-pi/2, pi/2) (got " + fmt(c.task.x0(j)) + ")");
    const double r = std::sqrt(c.tube.eps);
    if (c.tube.enabled && !(a + r <= lim))
      k.fail(r > a ? "tube.eps" : Checker::entry("task.x0", j),
             "the start tube E(x0, tube.eps I) leaves the bounder's domain: |x0[" +
                 std::to_string(j) + "]| + sqrt(tube.eps) must be <= " + fmt(lim) + " (got " +
                 fmt(a) + " + " + fmt(r) + ")");
  }
}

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

std::string array(const VecX& v) {
  std::string out = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) out += (i ? ", " : "") + fmtFloat(v(i));
  return out + "]";
}

const char* boolean(bool b) { return b ? "true" : "false"; }

void writeLoop(std::ostream& os, bool enabled, const LoopConfig& l) {
  os << "enabled = " << boolean(enabled) << "\n"
     << "N = " << l.N << "\n"
     << "steps = " << l.steps << "\n"
     << "dt = " << fmtFloat(l.dt) << "\n"
     << "R = " << array(l.Rdiag) << "\n"
     << "period = " << fmtFloat(l.period) << "\n"
     << "delay = " << fmtFloat(l.delay) << "\n"
     << "iterations = " << l.iterations << "\n"
     << "shift = " << boolean(l.shift) << "\n";
}

}  // namespace

ScenarioConfig parseScenario(std::string_view toml, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(toml, source);
  } catch (const toml::parse_error& e) {
    throw InvalidInput(source + ": line " + std::to_string(e.source().begin.line) + ": " +
                       std::string(e.description()));
  }

  ScenarioConfig c;
  Section top(root, "", source);
  top.string("scenario", c.scenario);

  if (const auto* t = top.table("model")) {
    Section s(*t, "model", source);
    ModelConfig& m = c.model;
    s.string("name", m.name);
    s.number("d0", m.d0);
    s.number("d1", m.d1);
    s.number("n0", m.n0);
    s.number("kT", m.kT);
    s.number("g", m.g);
    s.number("wall", m.wall);
    s.number("tilt_limit", m.tiltLimit);
    s.vector("Qw", 3, m.Qw);
    s.finish();
  }
  if (const auto* t = top.table("task")) {
    Section s(*t, "task", source);
    s.vector("x0", 10, c.task.x0);
    s.vector("xref", 10, c.task.xref);
    s.vector("P", 10, c.task.Pdiag);
    s.finish();
  }
  if (const auto* t = top.table("ce")) {
    Section s(*t, "ce", source);
    readLoop(s, c.ce.enabled, c.ce.loop);
    s.number("soft_weight", c.ce.softWeight);
    s.boolean("terminal_lqr", c.ce.terminalLqr);
    s.finish();
  }
  if (const auto* t = top.table("tube")) {
    Section s(*t, "tube", source);
    TubeConfig& u = c.tube;
    readLoop(s, u.enabled, u.loop);
    s.string("bounder", u.bounder);
    s.number("eps", u.eps);
    s.number("w_lambda_kappa", u.wLambdaKappa);
    s.number("w_K", u.wK);
    s.number("lambda_min", u.lambdaMin);
    s.number("lambda_max", u.lambdaMax);
    s.number("kappa_min", u.kappaMin);
    s.number("kappa_max", u.kappaMax);
    s.number("K_max", u.Kmax);
    s.boolean("terminal_lqr", u.terminalLqr);
    s.number("lqr_state_weight", u.lqrStateWeight);
    s.number("lqr_input_weight", u.lqrInputWeight);
    s.number("certify_step", u.certifyStep);
    s.number("K_step", u.Kstep);
    s.number("input_backoff", u.inputBackoff);
    s.number("state_backoff", u.stateBackoff);
    s.string("handover", u.handover);
    if (const auto* bt = s.table("braking")) {
      Section b(*bt, "tube.braking", source);
      b.boolean("enabled", u.braking.enabled);
      b.vector("input", 3, u.braking.input);
      b.number("horizon", u.braking.horizon);
      b.integer("points", u.braking.points);
      b.number("margin", u.braking.margin);
      b.finish();
    }
    s.finish();
  }
  if (const auto* t = top.table("sim")) {
    Section s(*t, "sim", source);
    SimConfig& m = c.sim;
    s.number("duration", m.duration);
    s.number("fine_period", m.finePeriod);
    s.string("disturbance", m.disturbance);
    s.number("disturbance_hold", m.disturbanceHold);
    s.number("disturbance_scale", m.disturbanceScale);
    s.integer("runs", m.runs);
    s.unsignedInteger("seed", m.seed);
    s.number("exit_tol", m.exitTol);
    s.finish();
  }
  top.finish();

  validateScenario(c, source);
  return c;
}

void validateScenario(const ScenarioConfig& c, const std::string& source) {
  const Checker k(source);

  // The name becomes the results folder results/<scenario>/: one plain path component.
  if (c.scenario.empty() || c.scenario == "." || c.scenario == ".." ||
      c.scenario.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                   "0123456789._-") != std::string::npos)
    k.fail("scenario", "must be a non-empty name of letters, digits, '.', '_' and '-' (got \"" +
                           c.scenario + "\")");

  const ModelConfig& m = c.model;
  k.oneOf("model.name", m.name, {"quadrotor"});
  k.positive("model.d0", m.d0);
  k.positive("model.d1", m.d1);
  k.positive("model.n0", m.n0);
  k.positive("model.kT", m.kT);
  k.positive("model.g", m.g);
  // The hover thrust g / kT (the controllers' reference input) must lie inside [0, 2 g].
  if (!(m.kT > 0.5))
    k.fail("model.kT",
           "must be > 0.5, for a hover thrust g / kT inside [0, 2 g] (got " + fmt(m.kT) + ")");
  k.finite("model.wall", m.wall);
  if (!(std::abs(m.wall) <= kMaxState))
    k.fail("model.wall", "must be in [-1e6, 1e6] (got " + fmt(m.wall) + ")");
  k.positive("model.tilt_limit", m.tiltLimit);
  if (!(m.tiltLimit < M_PI / 2))
    k.fail("model.tilt_limit", "must be < pi/2 (got " + fmt(m.tiltLimit) + ")");
  k.finiteEntries("model.Qw", m.Qw, 3);
  for (Eigen::Index i = 0; i < 3; ++i)
    if (!(m.Qw(i) > 0))
      k.fail(Checker::entry("model.Qw", i),
             "must be > 0 (Q_w must be positive definite) (got " + fmt(m.Qw(i)) + ")");

  const TaskConfig& t = c.task;
  k.finiteEntries("task.x0", t.x0, 10);
  k.finiteEntries("task.xref", t.xref, 10);
  // Squared errors of larger states lose the cost's precision (1e300 overflows it).
  for (const auto& [key, v] : {std::pair{"task.x0", &t.x0}, std::pair{"task.xref", &t.xref}})
    for (Eigen::Index i = 0; i < 10; ++i)
      if (!(std::abs((*v)(i)) <= kMaxState))
        k.fail(Checker::entry(key, i), "must be in [-1e6, 1e6] (got " + fmt((*v)(i)) + ")");
  k.finiteEntries("task.P", t.Pdiag, 10);
  for (Eigen::Index i = 0; i < 10; ++i) k.nonnegative(Checker::entry("task.P", i), t.Pdiag(i));
  if (!(t.x0(0) <= m.wall))
    k.fail("task.x0", "the initial state violates the state constraint x1 <= wall (x1 = " +
                          fmt(t.x0(0)) + ", model.wall = " + fmt(m.wall) + ")");
  if (!(t.xref(0) <= m.wall))
    k.fail("task.xref", "the target state violates the state constraint x1 <= wall (x1 = " +
                            fmt(t.xref(0)) + ", model.wall = " + fmt(m.wall) + ")");

  // The fine period first: the loops' checks refer to it.
  const SimConfig& s = c.sim;
  k.positive("sim.fine_period", s.finePeriod);
  checkLoop(k, "ce", c.ce.loop, s.finePeriod);
  if (!(c.ce.softWeight >= 0))  // +inf allowed: hard constraints
    k.fail("ce.soft_weight", "must be >= 0 (0 or inf: hard) (got " + fmt(c.ce.softWeight) + ")");
  checkLoop(k, "tube", c.tube.loop, s.finePeriod);
  // The tube controller's first guess is the first tube.N controls of the
  // certainty-equivalent solution from x0 (solved even when ce.enabled = false).
  if (c.tube.loop.N > c.ce.loop.N)
    k.fail("tube.N", "must be <= ce.N = " + std::to_string(c.ce.loop.N) +
                         ": the tube's first guess takes the first tube.N controls of the "
                         "certainty-equivalent solution from x0 (got " +
                         std::to_string(c.tube.loop.N) + ")");
  if (!c.ce.enabled && !c.tube.enabled)
    k.fail("ce.enabled", "at least one of ce.enabled and tube.enabled must be true");

  const TubeConfig& u = c.tube;
  k.oneOf("tube.bounder", u.bounder, {"trace", "volume", "printed"});
  k.positive("tube.eps", u.eps);
  k.nonnegative("tube.w_lambda_kappa", u.wLambdaKappa);
  k.nonnegative("tube.w_K", u.wK);
  k.positive("tube.lambda_min", u.lambdaMin);
  k.finite("tube.lambda_max", u.lambdaMax);
  if (!(u.lambdaMin <= u.lambdaMax))
    k.fail("tube.lambda_min",
           "must be <= tube.lambda_max = " + fmt(u.lambdaMax) + " (got " + fmt(u.lambdaMin) + ")");
  k.positive("tube.kappa_min", u.kappaMin);
  k.finite("tube.kappa_max", u.kappaMax);
  if (!(u.kappaMin <= u.kappaMax))
    k.fail("tube.kappa_min",
           "must be <= tube.kappa_max = " + fmt(u.kappaMax) + " (got " + fmt(u.kappaMin) + ")");
  k.positive("tube.K_max", u.Kmax);
  k.positive("tube.lqr_state_weight", u.lqrStateWeight);
  k.positive("tube.lqr_input_weight", u.lqrInputWeight);
  k.positive("tube.certify_step", u.certifyStep);
  k.multiple("tube.dt", u.loop.dt, u.certifyStep, "tube.certify_step");
  if (!(std::round(u.loop.dt / u.certifyStep) <= limits::kMaxPerInterval))
    k.fail("tube.certify_step",
           "tube.dt / tube.certify_step must be <= " + std::to_string(limits::kMaxPerInterval) +
               " grid steps per interval (got " + approx(u.loop.dt / u.certifyStep) + ")");
  k.nonnegative("tube.K_step", u.Kstep);
  k.nonnegative("tube.input_backoff", u.inputBackoff);
  if (!(u.inputBackoff < 0.5))
    k.fail("tube.input_backoff", "must be < 0.5 (got " + fmt(u.inputBackoff) + ")");
  k.nonnegative("tube.state_backoff", u.stateBackoff);
  k.oneOf("tube.handover", u.handover, {"fuse", "enclose", "inherit"});

  const BrakingConfig& b = u.braking;
  k.finiteEntries("tube.braking.input", b.input, 3);
  const std::array<double, 3> lo{-m.tiltLimit, -m.tiltLimit, 0.0};
  const std::array<double, 3> hi{m.tiltLimit, m.tiltLimit, 2.0 * m.g};
  for (Eigen::Index i = 0; i < 3; ++i)
    if (!(lo[i] <= b.input(i) && b.input(i) <= hi[i]))
      k.fail(Checker::entry("tube.braking.input", i),
             "outside the input box [" + fmt(lo[i]) + ", " + fmt(hi[i]) +
                 "] = [-tilt_limit, tilt_limit]^2 x [0, 2 g] (got " + fmt(b.input(i)) + ")");
  k.positiveAtMost("tube.braking.horizon", b.horizon, limits::kMaxHorizon);
  k.inRange("tube.braking.points", b.points, 1, limits::kMaxPoints);
  k.nonnegative("tube.braking.margin", b.margin);

  k.positive("sim.duration", s.duration);
  if (!(s.duration / s.finePeriod <= limits::kMaxFineSteps))
    k.fail(s.finePeriod < ScenarioConfig{}.sim.finePeriod ? "sim.fine_period" : "sim.duration",
           "sim.duration / sim.fine_period must be <= " +
               std::to_string(static_cast<long long>(limits::kMaxFineSteps)) +
               " fine steps per run (got " + approx(s.duration / s.finePeriod) + ")");
  for (const auto& [key, period] :
       {std::pair{"ce.period", c.ce.loop.period}, std::pair{"tube.period", u.loop.period}})
    if (!(s.duration >= period))
      k.fail("sim.duration", "must be >= " + std::string(key) + " = " + fmt(period) + " (got " +
                                 fmt(s.duration) + ")");
  k.oneOf("sim.disturbance", s.disturbance, {"uniform", "boundary", "adversarial", "none"});
  // A new disturbance at most every fine step (the plant holds w over each fine step).
  k.finite("sim.disturbance_hold", s.disturbanceHold);
  if (!(s.disturbanceHold >= s.finePeriod))
    k.fail("sim.disturbance_hold", "must be >= sim.fine_period = " + fmt(s.finePeriod) + " (got " +
                                       fmt(s.disturbanceHold) + ")");
  k.nonnegative("sim.disturbance_scale", s.disturbanceScale);
  k.inRange("sim.runs", s.runs, 1, limits::kMaxRuns);
  // TOML integers are signed 64-bit: a larger seed could not be written back by toToml.
  if (s.seed > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
    k.fail("sim.seed", "must be < 2^63 (got " + std::to_string(s.seed) + ")");
  k.nonnegative("sim.exit_tol", s.exitTol);

  checkModelTask(k, c);
  // Last: the estimate needs every size in range.
  checkMemory(c, MemoryShape{}, source);
}

ScenarioConfig loadScenario(const std::string& path) {
  // A directory opens and reads as empty (the default scenario): refuse anything but a file,
  // and a size that no scenario has (a device would read forever).
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec && ec != std::errc::no_such_file_or_directory)
    throw InvalidInput(path + ": cannot open the file for reading: " + ec.message());
  if (!fs::exists(st)) throw InvalidInput(path + ": no such file");
  if (fs::is_directory(st)) throw InvalidInput(path + ": is a directory, not a scenario file");
  if (!fs::is_regular_file(st)) throw InvalidInput(path + ": not a regular file");
  const auto size = fs::file_size(path, ec);
  if (ec) throw InvalidInput(path + ": cannot read the file: " + ec.message());
  if (size > static_cast<std::uintmax_t>(limits::kMaxConfigBytes))
    throw InvalidInput(path + ": larger than " + std::to_string(limits::kMaxConfigBytes) +
                       " bytes: not a scenario file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidInput(path + ": cannot open the file for reading");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InvalidInput(path + ": cannot read the file");
  return parseScenario(text.str(), path);
}

ScenarioConfig defaultScenario() {
  return parseScenario(embedded::kDefaultScenarioToml, "<embedded examples/quadrotor.toml>");
}

std::string toToml(const ScenarioConfig& c) {
  std::ostringstream os;
  const ModelConfig& m = c.model;
  const TubeConfig& u = c.tube;
  const SimConfig& s = c.sim;
  os << "# tubempc scenario (every key; docs/config.md)\n"
     << "scenario = " << quote(c.scenario) << "\n\n"
     << "[model]\n"
     << "name = " << quote(m.name) << "\n"
     << "d0 = " << fmtFloat(m.d0) << "\n"
     << "d1 = " << fmtFloat(m.d1) << "\n"
     << "n0 = " << fmtFloat(m.n0) << "\n"
     << "kT = " << fmtFloat(m.kT) << "\n"
     << "g = " << fmtFloat(m.g) << "\n"
     << "wall = " << fmtFloat(m.wall) << "\n"
     << "tilt_limit = " << fmtFloat(m.tiltLimit) << "\n"
     << "Qw = " << array(m.Qw) << "\n\n"
     << "[task]\n"
     << "x0 = " << array(c.task.x0) << "\n"
     << "xref = " << array(c.task.xref) << "\n"
     << "P = " << array(c.task.Pdiag) << "\n\n"
     << "[ce]\n";
  writeLoop(os, c.ce.enabled, c.ce.loop);
  os << "soft_weight = " << fmtFloat(c.ce.softWeight) << "\n"
     << "terminal_lqr = " << boolean(c.ce.terminalLqr) << "\n";
  os << "\n[tube]\n";
  writeLoop(os, u.enabled, u.loop);
  os << "bounder = " << quote(u.bounder) << "\n"
     << "eps = " << fmtFloat(u.eps) << "\n"
     << "w_lambda_kappa = " << fmtFloat(u.wLambdaKappa) << "\n"
     << "w_K = " << fmtFloat(u.wK) << "\n"
     << "lambda_min = " << fmtFloat(u.lambdaMin) << "\n"
     << "lambda_max = " << fmtFloat(u.lambdaMax) << "\n"
     << "kappa_min = " << fmtFloat(u.kappaMin) << "\n"
     << "kappa_max = " << fmtFloat(u.kappaMax) << "\n"
     << "K_max = " << fmtFloat(u.Kmax) << "\n"
     << "terminal_lqr = " << boolean(u.terminalLqr) << "\n"
     << "lqr_state_weight = " << fmtFloat(u.lqrStateWeight) << "\n"
     << "lqr_input_weight = " << fmtFloat(u.lqrInputWeight) << "\n"
     << "certify_step = " << fmtFloat(u.certifyStep) << "\n"
     << "K_step = " << fmtFloat(u.Kstep) << "\n"
     << "input_backoff = " << fmtFloat(u.inputBackoff) << "\n"
     << "state_backoff = " << fmtFloat(u.stateBackoff) << "\n"
     << "handover = " << quote(u.handover) << "\n\n"
     << "[tube.braking]\n"
     << "enabled = " << boolean(u.braking.enabled) << "\n"
     << "input = " << array(u.braking.input) << "\n"
     << "horizon = " << fmtFloat(u.braking.horizon) << "\n"
     << "points = " << u.braking.points << "\n"
     << "margin = " << fmtFloat(u.braking.margin) << "\n\n"
     << "[sim]\n"
     << "duration = " << fmtFloat(s.duration) << "\n"
     << "fine_period = " << fmtFloat(s.finePeriod) << "\n"
     << "disturbance = " << quote(s.disturbance) << "\n"
     << "disturbance_hold = " << fmtFloat(s.disturbanceHold) << "\n"
     << "disturbance_scale = " << fmtFloat(s.disturbanceScale) << "\n"
     << "runs = " << s.runs << "\n"
     << "seed = " << s.seed << "\n"
     << "exit_tol = " << fmtFloat(s.exitTol) << "\n";
  return os.str();
}

}  // namespace tubempc
