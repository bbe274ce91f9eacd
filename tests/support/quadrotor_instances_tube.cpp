// The quadrotor's tube OCP and RTI solver instances (quadrotor_instances.hpp).
#include "support/quadrotor_instances.hpp"

namespace tubempc {

template class TubeJacobian<QuadrotorTubeDynamics>;
template class TubeOcp<QuadrotorTubeDynamics>;
template class RtiSolver<TubeOcp<QuadrotorTubeDynamics>>;
template TubeInit<QuadrotorTubeDynamics> initialiseTube<QuadrotorTubeDynamics>(
    TubeOcp<QuadrotorTubeDynamics>&, const VecX&, const std::vector<VecX>&, const RtiOptions&, int,
    double, const HeuristicOptions&);

}  // namespace tubempc
