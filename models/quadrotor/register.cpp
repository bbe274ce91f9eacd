// The quadrotor of the paper (Table I) as a registered model (scenario/model_registry.hpp): its
// [model] keys, its default scenario (examples/quadrotor.toml), names and units for the
// outputs, the checks its Lemma 1 bounder needs, its two bounders (the automatic one and
// Lemma 1's), and the paper's settings as the reference rows of bench and validate.
#include <cmath>

#include "quadrotor/bounder.hpp"
#include "quadrotor/settings.hpp"
#include "tubempc/compose/model_checks.hpp"
#include "tubempc/compose/model_commands.hpp"
#include "tubempc/compose/model_info.hpp"

namespace tubempc {

namespace {

using namespace keys;

std::vector<Key> quadrotorKeys() {
  return {
      {.name = "d0",
       .field = modelParam<&QuadrotorParams::d0>,
       .range = gt(0),
       .unit = "1/s²",
       .doc = "attitude-loop stiffness: `x9' = -d0 x7 + n0 u1`"},
      {.name = "d1",
       .field = modelParam<&QuadrotorParams::d1>,
       .range = gt(0),
       .unit = "1/s",
       .doc = "attitude-loop damping: `x7' = -d1 x7 + x9`"},
      {.name = "n0",
       .field = modelParam<&QuadrotorParams::n0>,
       .range = gt(0),
       .unit = "1/s²",
       .doc = "attitude-loop input gain"},
      {.name = "kT",
       .field = modelParam<&QuadrotorParams::kT>,
       .range = gt(0).gt(0.5).because(", for a hover thrust g / kT inside [0, 2 g]"),
       .doc = "thrust coefficient: `x6' = -g + kT u3`"},
      {.name = "g",
       .field = modelParam<&QuadrotorParams::g>,
       .range = gt(0),
       .unit = "m/s²",
       .doc = "gravity; also sets the thrust range `[0, 2 g]`"},
      {.name = "wall",
       .field = modelParam<&QuadrotorParams::wall>,
       .range = within(-1e6, 1e6).as("[-1e6, 1e6]"),
       .unit = "m",
       .doc = "state constraint `x1 <= wall`"},
      {.name = "tilt_limit",
       .field = modelParam<&QuadrotorParams::tiltLimit>,
       .range = gt(0).lt(M_PI / 2).as("pi/2"),
       .unit = "rad",
       .doc = "`abs(u1), abs(u2) <= tilt_limit` (the default is π/9)"},
      {.name = "Qw",
       .field = modelParam<&QuadrotorParams::Qw>,
       .entries = kNw,
       .range = gt(0).because(" (Q_w must be positive definite)"),
       .unit = "(m/s)²",
       .doc = "diagonal of `Q_w`. The wind `w` enters the position rates and lies in "
              "`W = E(0, Q_w)` (`q_w = 0`, fixed).",
       .scalesW = Key::WScale::Shape},
  };
}

// 2. The default scenario, the embedded one (examples/quadrotor.toml spells it out): the
// paper's task of Table I with the terminal ingredients of method 8.4 that keep the tube
// controller safe.
ScenarioConfig quadrotorDefaults() {
  ScenarioConfig c;
  c.scenario = "quadrotor";
  c.model.name = "quadrotor";
  const QuadrotorParams p;
  c.model.params = p;
  c.task.x0 = (VecX(10) << 0, 2, 0, 0, 0, 0, 0, 0, 0, 0).finished();
  c.task.xref = (VecX(10) << 3, 3, 10, 0, 0, 0, 0, 0, 0, 0).finished();
  c.task.Pdiag = (VecX(10) << 1, 1, 1, 0, 0, 0, 0, 0, 0, 0).finished();
  setDiscretisation(c, {.N = 6, .steps = 3, .dt = 0.2, .Rdiag = VecX::Constant(3, 1e-2)});
  c.tube.loop.N = 3;
  c.tube.loop.steps = 6;  // the paper's 3 lets Q lose definiteness (method section 8)
  // The hand-over delay: well above the latency `tubempc realtime` measures (docs/realtime.md).
  c.tube.loop.delay = 0.02;
  c.tube.bounder = "trace";  // Lemma 1 (bounder.hpp)
  // The braking tail's input: 0.6 of the lower pitch bound, no roll, hover thrust.
  c.tube.braking.input = Vec<3>(-0.6 * M_PI / 9, 0.0, p.g / p.kT);
  c.tube.terminalSetRadiusScale = VecX::Ones(10);
  return c;
}

ModelInfo quadrotorInfo(const ScenarioConfig& c) {
  const Quadrotor m(modelParams<QuadrotorParams>(c.model));
  ModelInfo info = makeModelInfo(
      m,
      {{"p_x", "m"},
       {"p_y", "m"},
       {"p_z", "m"},
       {"v_x", "m/s"},
       {"v_y", "m/s"},
       {"v_z", "m/s"},
       {"pitch", "rad"},
       {"roll", "rad"},
       {"pitch rate", "rad/s"},
       {"roll rate", "rad/s"}},
      {{"pitch cmd", "rad"}, {"roll cmd", "rad"}, {"thrust", "m/s² / kT"}}, "s", {0, 2});
  info.domainLimits = static_cast<int>(QuadrotorBounder(m).domainLimits().size());
  info.paperModel = true;
  return info;
}

// The Lemma 1 bounder is defined for |q_j| + sqrt(Q_jj) below its limit on the tilt angles
// (tan), and the start tube is E(x0, tube.eps I).
void quadrotorCheck(const ScenarioConfig& c, const std::string& source) {
  const Quadrotor m(modelParams<QuadrotorParams>(c.model));
  checkTaskEquilibrium(m, c, source);
  const QuadrotorBounder bounder(m);
  for (const auto& [j, lim] : bounder.domainLimits()) {
    const double a = std::abs(c.task.x0(j));
    const std::string x0j = "task.x0[" + std::to_string(j) + "]";
    if (!(a < M_PI / 2))
      fail(source, x0j, "an angle must be inside (-pi/2, pi/2) (got " + fmt(c.task.x0(j)) + ")");
    const double r = std::sqrt(c.tube.eps);
    if (c.tube.enabled && !(a + r <= lim))
      fail(source, r > a ? "tube.eps" : x0j,
           "the start tube E(x0, tube.eps I) leaves the bounder's domain: |x0[" +
               std::to_string(j) + "]| + sqrt(tube.eps) must be <= " + fmt(lim) + " (got " +
               fmt(a) + " + " + fmt(r) + ")");
  }
}

// The bounders: Lemma 1's in the form tube.bounder names, and the automatic one with Lemma 1's
// domain (|pitch|, |roll| + radius <= 1.3, away from tan's pole), which the tube OCP then
// imposes (docs/bounder.md, "Using it").
QuadrotorBounder lemma1(const Quadrotor& m, const ScenarioConfig& c) {
  return QuadrotorBounder(m, QuadrotorBounder::parseForm(c.tube.bounder));
}

AutoBounder<Quadrotor> automatic(const Quadrotor& m, const ScenarioConfig&) {
  AutoBounderOptions o;
  for (const auto& [j, lim] : QuadrotorBounder(m).domainLimits())
    o.domainLimits.push_back({j, lim});
  return AutoBounder<Quadrotor>(m, o);
}

// `tubempc bench`'s reference rows: the paper's settings (models/quadrotor/settings.hpp: one RTI
// per 0.2 s sample, 3 RK4 steps, no terminal ingredients) and the paper's figures.
void paperBench(int ceRtis, int tubeRtis, std::uint64_t seed, RtiBenchReport& r) {
  r.referenceUs = {{"ce_rti", 159},
                   {"tube_rti", 81600},
                   {"acado_here_ce_rti", 19},
                   {"acado_here_tube_rti", 4900}};
  const Quadrotor m;
  const QuadrotorTask task;
  const CeOcpSettings ce = quadrotorCeSettings(m, task);
  // The paper's OCPs become infeasible on the way (method section 8.4): each flight is timed
  // up to its first failed RTI, then restarts from x0.
  BenchLoop paper;
  paper.restartOnFailure = true;
  r.rows.push_back(benchCe("ce", m, ce, RtiOptions{}, task.x0, ceRtis, paper, seed));
  RtiOptions opt;
  opt.rolloutNodes = true;
  opt.meritLineSearch = true;
  r.rows.push_back(benchTube("tube", m, QuadrotorBounder(m), quadrotorTubeSettings(m, task), ce,
                             opt, task.x0, tubeRtis, paper, seed + 1));
}

// `tubempc validate`'s reference blocks: the paper's settings (ce, tube: 3 RK4 steps, no
// terminal ingredients, free gains).
void paperValidate(const ValidationOptions& o, ValidationReport& r) {
  const Quadrotor m;
  const QuadrotorTask task;
  IpoptOptions io;
  io.maxIter = o.ipoptIterations;
  const CeOcpSettings ce = quadrotorCeSettings(m, task);
  r.blocks.push_back(validateCe("ce", m, ce, task.x0, io, o.tol));
  if (!o.ceOnly)
    r.blocks.push_back(validateTube("tube", m, QuadrotorBounder(m), ce,
                                    quadrotorTubeSettings(m, task), task.x0, tubeSqpOptions(),
                                    false, o.sqpIterations, stalledObjectiveAcceptance(io), o.tol));
}

}  // namespace

// The heaviest instances of the commands above, defined here explicitly so that the tests and
// benchmarks, which declare them extern (tests/support/quadrotor_instances.hpp), link these
// instead of compiling their own.
using QuadrotorTube = TubeDynamics<Quadrotor, QuadrotorBounder>;
template class TubeJacobian<QuadrotorTube>;
template class TubeOcp<QuadrotorTube>;
template class RtiSolver<TubeOcp<QuadrotorTube>>;
template class TubeController<QuadrotorTube>;
template class CeOcp<Quadrotor>;
template class RtiSolver<CeOcp<Quadrotor>>;
template class CeController<Quadrotor>;
template TubeInit<QuadrotorTube> initialiseTube<QuadrotorTube>(TubeOcp<QuadrotorTube>&, const VecX&,
                                                               const std::vector<VecX>&,
                                                               const RtiOptions&, int, double,
                                                               const HeuristicOptions&);
template std::vector<VecX> ceCentreInputs<Quadrotor>(const CeOcp<Quadrotor>&, const VecX&, int,
                                                     int);
template RunResult runTubeLoop<QuadrotorTube>(TubeController<QuadrotorTube>&,
                                              const PublishedTube<10, 3>&, const VecX&, const VecX&,
                                              const LoopTiming&, const ClosedLoopOptions&);
template RunResult runCeLoop<Quadrotor>(CeController<Quadrotor>&, const Quadrotor&, const VecX&,
                                        const VecX&, const LoopTiming&, const ClosedLoopOptions&);

const ModelEntry& modelEntry_quadrotor() {
  static const ModelEntry e = modelEntry<Quadrotor>(
      {.name = "quadrotor",
       .summary = "the paper's quadrotor (Table I): 10 states, 3 inputs, wind; a wall x1 <= 4",
       .keys = quadrotorKeys,
       .defaults = quadrotorDefaults,
       .info = quadrotorInfo,
       .check = quadrotorCheck,
       .referenceBench = paperBench,
       .referenceValidate = paperValidate},
      {bounderEntry<Quadrotor, QuadrotorParams, automatic>({"auto"}),
       bounderEntry<Quadrotor, QuadrotorParams, lemma1>({"trace", "volume", "printed"})});
  return e;
}

}  // namespace tubempc
