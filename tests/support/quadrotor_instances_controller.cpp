// The quadrotor's tube controller and its closed loop (quadrotor_instances.hpp).
#include "support/quadrotor_instances.hpp"

namespace tubempc {

template class TubeController<QuadrotorTubeDynamics>;
template RunResult runTubeLoop<QuadrotorTubeDynamics>(TubeController<QuadrotorTubeDynamics>&,
                                                      const PublishedTube<10, 3>&, const VecX&,
                                                      const VecX&, const LoopTiming&,
                                                      const ClosedLoopOptions&);

}  // namespace tubempc
