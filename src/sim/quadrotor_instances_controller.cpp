// The quadrotor's tube controller and its closed loop (sim/quadrotor_instances.hpp).
#include "tubempc/sim/quadrotor_instances.hpp"

namespace tubempc {

template class TubeController<QuadrotorTubeDynamics>;
template RunResult runTubeLoop<QuadrotorTubeDynamics>(TubeController<QuadrotorTubeDynamics>&,
                                                      const PublishedTube<10, 3>&, const VecX&,
                                                      const VecX&, const LoopTiming&,
                                                      const ClosedLoopOptions&);

}  // namespace tubempc
