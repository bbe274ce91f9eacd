// The memory estimate of a run (include/tubempc/sim/memory_estimate.hpp). Each part mirrors
// what the code allocates: sim/scenario_runner.hpp (results, recorded rows, publication
// buffers), rti/rti_memory.hpp and qp/ (solver workspaces), app/run_command.cpp (the summary's
// copies of the timing samples).
#include "tubempc/sim/memory_estimate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <initializer_list>

#include "tubempc/core/error.hpp"
#include "tubempc/core/format.hpp"
#include "tubempc/rti/rti_memory.hpp"
#include "tubempc/scenario/model_registry.hpp"
#include "tubempc/sim/closed_loop.hpp"

namespace tubempc {

namespace {

constexpr double kMalloc = 16;  // heap bookkeeping per allocation [bytes]

// The sizes of the configured model: its dimensions (the registry) and its constraint rows.
struct Sizes {
  double nx, nu, nz, nv;  ///< states, inputs; tube states and controls (tube/tube_dynamics.hpp)
  double stateRows;       ///< rows of C^T x <= c
  double domainRows;      ///< the bounder's domain limits, both sides
  double feedbackSample;  ///< bytes of a FeedbackSample<nx, nu> (control/boundary_feedback.hpp)
};

Sizes sizesOf(const ScenarioConfig& c) {
  const ModelEntry& e = findModel(c.model.name);
  Sizes z;
  z.nx = e.nx;
  z.nu = e.nu;
  z.nz = e.nx + symSize(e.nx);    // TubeLayout::nz
  z.nv = 2 + e.nu + e.nu * e.nx;  // TubeLayout::nv: lambda, kappa, u_x, K
  const ModelInfo info = e.info(c);
  z.stateRows = static_cast<double>(info.C.cols());
  z.domainRows = 2.0 * info.domainLimits;
  z.feedbackSample = 8.0 * (e.nx + e.nu + e.nu * e.nu + e.nu * e.nx + 1);
  return z;
}

// A key and how far its value is beyond the default, in the direction that costs memory.
struct Factor {
  std::string key;
  double ratio;
};

std::string culprit(std::initializer_list<Factor> fs) {
  const Factor* best = fs.begin();
  for (const Factor& f : fs)
    if (f.ratio > best->ratio) best = &f;
  return best->key;
}

std::string str(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.0f", v);
  return buf;
}

// One RtiSolver: its memory and workspace as rti/rti_memory.hpp sizes them (with nr = nx + nu
// residuals per node, nx terminal and nu control residuals), and its dense QP (qp/): the
// Hessian, the constraint rows and about four nU x nU factors.
double solverBytes(double N, double steps, double nx, double nu, double nh, double nhT) {
  OcpDims o;
  o.N = static_cast<int>(N);
  o.steps = static_cast<int>(steps);
  o.nx = static_cast<int>(nx);
  o.nu = static_cast<int>(nu);
  o.nh = static_cast<int>(nh);
  o.nhT = static_cast<int>(nhT);
  o.nr = o.nx + o.nu;
  o.nrT = o.nx;
  o.nru = o.nu;
  const RtiDims d(o);
  const double nU = d.nU, nc = d.nc;
  return 8 * (rtiDoubles(d) + nc * (nU + 8) + 5 * nU * nU);
}

double samplesPerRun(const SimConfig& s, const LoopConfig& l) {
  return std::ceil(s.duration / l.period - 1e-9) + 1;
}

}  // namespace

std::vector<MemoryPart> estimateMemory(const ScenarioConfig& c, const MemoryShape& shape) {
  // The model's defaults: each part names the key farthest beyond its own.
  const ScenarioConfig d = findModel(c.model.name).defaults();
  const Sizes z = sizesOf(c);
  const double kNx = z.nx, kNu = z.nu, kStateRows = z.stateRows;
  const SimConfig& s = c.sim;
  const bool ce = shape.ce && c.ce.enabled, tube = shape.tube && c.tube.enabled;
  const double runs = std::max(0, s.runs);
  const double tasks = (runs + 1) * ((ce ? 1 : 0) + (tube ? 1 : 0));
  const double workers = std::max(1.0, std::min<double>(std::max(1, shape.jobs), tasks));
  const double fineSteps = std::floor(s.duration / s.finePeriod + 1e-9);
  const double recordSteps = std::max(1.0, std::round(shape.recordEvery / s.finePeriod));
  const double rowsPerRun = std::floor(fineSteps / recordSteps) + 1;
  const double recorded = std::min<double>(runs, std::max(0, shape.recordRuns)) + 1;
  std::vector<MemoryPart> parts;

  for (const bool isTube : {false, true}) {
    if (!(isTube ? tube : ce)) continue;
    const std::string p = isTube ? "tube" : "ce";
    const LoopConfig& l = isTube ? c.tube.loop : c.ce.loop;
    const LoopConfig& dl = isTube ? d.tube.loop : d.ce.loop;
    const double samples = samplesPerRun(s, l);
    // Per sample: every RTI's RtiInfo and its six timings in the summary, the sample (and
    // certification) times twice; vectors grow to at most twice their size.
    const double perSample =
        l.iterations * (sizeof(RtiInfo) + 6 * sizeof(double)) + (isTube ? 4 : 2) * sizeof(double);
    // A run's full result lives until it is folded into the digest (sim/run_digest.hpp): the
    // runs in flight and those waiting for an earlier one, about twice the workers, plus the
    // recorded ones; the digest's sketches hold a few thousand buckets whatever the count.
    const double held = std::min(runs + 1, 2 * workers + recorded);
    parts.push_back({culprit({{"sim.duration", s.duration / d.sim.duration},
                              {p + ".period", dl.period / l.period},
                              {p + ".iterations", double(l.iterations) / dl.iterations}}),
                     "the results of " + str(held) + " runs held at once, of " + str(samples) +
                         " " + p + " MPC samples",
                     held * (sizeof(RunResult) + 2 * samples * perSample) + 10 * 4096 * 8});

    const double rowHeap =
        isTube ? (2 * kNx + kNx + kNu) * 8 + 4 * kMalloc : (kNx + kNu) * 8 + 2 * kMalloc;
    parts.push_back({"sim.duration",
                     "the recorded trajectories of " + str(recorded) + " runs x " +
                         str(rowsPerRun) + " rows (" + p + ")",
                     recorded * rowsPerRun * (2 * sizeof(TrajectoryRow) + rowHeap)});
  }

  if (tube) {
    const TubeConfig& u = c.tube;
    const LoopConfig& l = u.loop;
    // Every published tube of the nominal run, on the recording grid.
    const double rowsPerTube = std::floor(l.N * l.dt / (recordSteps * s.finePeriod) + 1e-9) + 1;
    parts.push_back(
        {culprit({{"sim.duration", s.duration / d.sim.duration},
                  {"tube.period", d.tube.loop.period / l.period},
                  {"tube.N", double(l.N) / d.tube.loop.N},
                  {"tube.dt", l.dt / d.tube.loop.dt}}),
         "the recorded tubes of the nominal run",
         samplesPerRun(s, l) * rowsPerTube * (2 * sizeof(TubeRow) + 2 * kNx * 8 + 2 * kMalloc)});

    // Two publication buffers per worker (active, back) beside the start tube and, while
    // setting up, the Fig. 3 tube; the realtime mode has six (its triple buffer, the start
    // tube, the MPC thread's copy, the prototype).
    const double perInterval = std::round(l.dt / u.certifyStep);
    // The certified backup tail rides along, its first interval on the horizon's grid and the
    // others on their own coarser one (control/published_tube.hpp).
    const double tailIntervals =
        u.braking.enabled ? std::ceil(u.braking.horizon / l.dt - 1e-9) : 0.0;
    const double perBuffer =
        publishedTubeSamples<double>(l.N, perInterval, tailIntervals, BackupTail{}.perInterval) *
        (z.feedbackSample + 8 * kNx * kNx);
    parts.push_back({culprit({{"tube.certify_step", d.tube.certifyStep / u.certifyStep},
                              {"tube.dt", l.dt / d.tube.loop.dt},
                              {"tube.N", double(l.N) / d.tube.loop.N}}),
                     "the publication buffers of " + str(l.N) + " x " + str(perInterval + 1) +
                         " samples (tube.N x tube.dt / tube.certify_step)",
                     std::max(2 * workers + 2, 6.0) * perBuffer});

    const double nh = 2 * kNu + kStateRows + z.domainRows;
    const double tail = u.braking.enabled ? u.braking.points * kStateRows : 0;
    parts.push_back(
        {culprit({{"tube.N", double(l.N) / d.tube.loop.N},
                  {"tube.steps", double(l.steps) / d.tube.loop.steps},
                  {"tube.braking.points",
                   u.braking.enabled ? double(u.braking.points) / d.tube.braking.points : 0.0}}),
         "the tube OCP solvers", (workers + 2) * solverBytes(l.N, l.steps, z.nz, z.nv, nh, tail)});
  }
  // The certainty-equivalent OCP is solved once for the tube's first guess even without [ce].
  if (ce || tube) {
    const LoopConfig& l = c.ce.loop;
    parts.push_back(
        {culprit({{"ce.N", double(l.N) / d.ce.loop.N},
                  {"ce.steps", double(l.steps) / d.ce.loop.steps}}),
         "the certainty-equivalent OCP solvers",
         ((ce ? workers : 0) + 1) * solverBytes(l.N, l.steps, kNx, kNu, kStateRows, kStateRows)});
  }
  return parts;
}

void checkMemory(const ScenarioConfig& c, const MemoryShape& shape, const std::string& source) {
  const std::vector<MemoryPart> parts = estimateMemory(c, shape);
  double total = 0;
  const MemoryPart* largest = nullptr;
  for (const MemoryPart& p : parts) {
    total += p.bytes;
    if (!largest || p.bytes > largest->bytes) largest = &p;
  }
  if (!(total <= limits::kMaxMemoryBytes) && largest)
    throw InvalidInput(source + ": " + largest->key + ": the run would need about " +
                       significant(total * 1e-9) + " GB of memory (limit " +
                       significant(limits::kMaxMemoryBytes * 1e-9) + " GB), " +
                       significant(largest->bytes * 1e-9) + " GB of it for " + largest->what);
}

}  // namespace tubempc
