// Parsing and checking scenario files. The keys themselves, their types, ranges and docs are
// defined once in src/scenario/config_keys.cpp; this file adds what involves several keys (the
// cross-key checks, in validateScenario after every key's own range check) and the file
// handling.
#include "tubempc/compose/load_scenario.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "tubempc/core/error.hpp"
#include "tubempc/core/format.hpp"
#include "tubempc/embedded.hpp"
#include "tubempc/scenario/key_table.hpp"
#include "tubempc/scenario/model_registry.hpp"
#include "tubempc/sim/memory_estimate.hpp"

namespace tubempc {

namespace {

using keys::fmt;

// "key[i]" (indices from 0) names one entry of an array.
std::string entry(const std::string& key, Eigen::Index i) {
  return key + "[" + std::to_string(i) + "]";
}

// The cross-key checks' messages.
class Checker {
 public:
  explicit Checker(const std::string& source) : source_(source) {}

  [[noreturn]] void fail(const std::string& key, const std::string& msg) const {
    keys::fail(source_, key, msg);
  }
  // v an integer multiple (>= 0) of unit, to a relative 1e-9: 0.2 / 20e-6 is 9999.99... in
  // binary floating point.
  void multiple(const std::string& key, double v, double unit, const std::string& unitKey) const {
    const double r = v / unit;
    if (!(std::abs(r - std::round(r)) <= 1e-9 * std::max(1.0, r)))
      fail(key, "must be an integer multiple of " + unitKey + " = " + fmt(unit) + " (got " +
                    fmt(v) + ")");
  }

 private:
  const std::string& source_;
};

// A loop's delay and period against each other and the fine grid.
void checkLoop(const Checker& c, const std::string& p, const LoopConfig& l, double finePeriod) {
  if (!(l.delay < l.period))
    c.fail(p + ".delay",
           "must be < " + p + ".period = " + fmt(l.period) + " (got " + fmt(l.delay) + ")");
  // The loop runs on the fine grid: MPC updates and their delayed application happen at
  // fine steps only.
  c.multiple(p + ".period", l.period, finePeriod, "sim.fine_period");
  c.multiple(p + ".delay", l.delay, finePeriod, "sim.fine_period");
}

// The checks every model shares, on its system data: the task inside the state constraints,
// the backup input inside the input box, a bounder the model has.
void checkModelTask(const Checker& k, const ScenarioConfig& c, const ModelInfo& info) {
  for (const auto& [key, x] : {std::pair{"task.x0", &c.task.x0}, {"task.xref", &c.task.xref}})
    for (Eigen::Index r = 0; r < info.C.cols(); ++r) {
      const double v = info.C.col(r).dot(*x);
      if (!(v <= info.c(r)))
        k.fail(key, std::string(key == std::string("task.x0") ? "the initial" : "the target") +
                        " state violates the state constraint " +
                        info.constraintText(static_cast<int>(r)) + " (the left side is " + fmt(v) +
                        ")");
    }
  const VecX& b = c.tube.braking.input;
  for (Eigen::Index i = 0; i < b.size(); ++i)
    if (!(info.uLo(i) <= b(i) && b(i) <= info.uHi(i)))
      k.fail(entry("tube.braking.input", i),
             "outside the input box [" + fmt(info.uLo(i)) + ", " + fmt(info.uHi(i)) + "] of " +
                 info.inputs[static_cast<std::size_t>(i)].name + " (got " + fmt(b(i)) + ")");
  try {
    findModel(c.model.name).bounder(c.tube.bounder);
  } catch (const InvalidInput& e) {
    k.fail("tube.bounder", e.what());
  }
}

}  // namespace

ScenarioConfig parseScenario(std::string_view toml, const std::string& source) {
  ScenarioConfig c = keys::readKeys(toml, source);
  validateScenario(c, source);
  return c;
}

void validateScenario(const ScenarioConfig& c, const std::string& source) {
  try {
    findModel(c.model.name);
  } catch (const InvalidInput& e) {
    throw InvalidInput(source + ": " + e.what());
  }
  // Every key's own range (src/scenario/config_keys.cpp), in definition order.
  keys::checkKeys(c, source);

  // Then what involves several keys; each check may rely on every key being in its range.
  const Checker k(source);
  const SimConfig& s = c.sim;
  checkLoop(k, "ce", c.ce.loop, s.finePeriod);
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
  if (!(u.lambdaMin <= u.lambdaMax))
    k.fail("tube.lambda_min",
           "must be <= tube.lambda_max = " + fmt(u.lambdaMax) + " (got " + fmt(u.lambdaMin) + ")");
  if (!(u.kappaMin <= u.kappaMax))
    k.fail("tube.kappa_min",
           "must be <= tube.kappa_max = " + fmt(u.kappaMax) + " (got " + fmt(u.kappaMin) + ")");
  if (u.mode == TubeMode::ZeroOrder &&
      (u.terminalSet == TerminalSetUse::Soft || u.terminalSet == TerminalSetUse::Hard))
    k.fail("tube.mode", "\"zero_order\" needs tube.terminal_set = \"none\" or \"backup\" (got \"" +
                            std::string(choiceName(u.terminalSet)) +
                            "\"): a soft or hard terminal set is a term of the full "
                            "tube OCP");
  k.multiple("tube.dt", u.loop.dt, u.certifyStep, "tube.certify_step");
  if (!(std::round(u.loop.dt / u.certifyStep) <= limits::kMaxPerInterval))
    k.fail("tube.certify_step",
           "tube.dt / tube.certify_step must be <= " + std::to_string(limits::kMaxPerInterval) +
               " grid steps per interval (got " + significant(u.loop.dt / u.certifyStep, 6) + ")");

  if (!(s.duration / s.finePeriod <= limits::kMaxFineSteps))
    k.fail(s.finePeriod < ScenarioConfig{}.sim.finePeriod ? "sim.fine_period" : "sim.duration",
           "sim.duration / sim.fine_period must be <= " +
               std::to_string(static_cast<long long>(limits::kMaxFineSteps)) +
               " fine steps per run (got " + significant(s.duration / s.finePeriod, 6) + ")");
  for (const auto& [key, period] :
       {std::pair{"ce.period", c.ce.loop.period}, std::pair{"tube.period", u.loop.period}})
    if (!(s.duration >= period))
      k.fail("sim.duration", "must be >= " + std::string(key) + " = " + fmt(period) + " (got " +
                                 fmt(s.duration) + ")");
  if (!(s.maxHold >= s.finePeriod))
    k.fail("sim.max_hold",
           "must be >= sim.fine_period = " + fmt(s.finePeriod) + " (got " + fmt(s.maxHold) + ")");
  // A new disturbance at most every fine step (the plant holds w over each fine step).
  if (!(s.disturbanceHold >= s.finePeriod))
    k.fail("sim.disturbance_hold", "must be >= sim.fine_period = " + fmt(s.finePeriod) + " (got " +
                                       fmt(s.disturbanceHold) + ")");

  const ModelEntry& model = findModel(c.model.name);
  ModelInfo info;
  try {
    info = model.info(c);
  } catch (const InvalidInput& e) {
    k.fail("model", e.what());  // parameters the model rejects
  }
  checkModelTask(k, c, info);
  model.check(c, source);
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
  return "# tubempc scenario (every key; docs/config.md)\n" + keys::writeKeys(c);
}

}  // namespace tubempc
