// The quadrotor's heavy template instances for the tests and benchmarks: the tube and
// certainty-equivalent RTI solvers, OCPs and controllers and their closed loops. The library
// defines them once (models/quadrotor/register.cpp, whose commands use them); declared extern
// here, they are linked from there instead of compiled again in every file that uses them
// (docs/performance.md, "Build time"). Include it before their first use; it changes no code.
#pragma once
#include "quadrotor/bounder.hpp"
#include "tubempc/control/ce_controller.hpp"
#include "tubempc/control/tube_controller.hpp"
#include "tubempc/control/tube_init.hpp"
#include "tubempc/sim/closed_loop.hpp"

namespace tubempc {

using QuadrotorTubeDynamics = TubeDynamics<Quadrotor, QuadrotorBounder>;

extern template class TubeJacobian<QuadrotorTubeDynamics>;
extern template class TubeOcp<QuadrotorTubeDynamics>;
extern template class RtiSolver<TubeOcp<QuadrotorTubeDynamics>>;
extern template class TubeController<QuadrotorTubeDynamics>;
extern template class CeOcp<Quadrotor>;
extern template class RtiSolver<CeOcp<Quadrotor>>;
extern template class CeController<Quadrotor>;

extern template TubeInit<QuadrotorTubeDynamics> initialiseTube<QuadrotorTubeDynamics>(
    TubeOcp<QuadrotorTubeDynamics>&, const VecX&, const std::vector<VecX>&, const RtiOptions&, int,
    double, const HeuristicOptions&);
extern template std::vector<VecX> ceCentreInputs<Quadrotor>(const CeOcp<Quadrotor>&, const VecX&,
                                                            int, int);
extern template RunResult runTubeLoop<QuadrotorTubeDynamics>(TubeController<QuadrotorTubeDynamics>&,
                                                             const PublishedTube<10, 3>&,
                                                             const VecX&, const VecX&,
                                                             const LoopTiming&,
                                                             const ClosedLoopOptions&);
extern template RunResult runCeLoop<Quadrotor>(CeController<Quadrotor>&, const Quadrotor&,
                                               const VecX&, const VecX&, const LoopTiming&,
                                               const ClosedLoopOptions&);

}  // namespace tubempc
