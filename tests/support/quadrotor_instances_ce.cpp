// The quadrotor's certainty-equivalent OCP, RTI solver, controller and closed loop
// (quadrotor_instances.hpp).
#include "support/quadrotor_instances.hpp"

namespace tubempc {

template class CeOcp<Quadrotor>;
template class RtiSolver<CeOcp<Quadrotor>>;
template class CeController<Quadrotor>;
template std::vector<VecX> ceCentreInputs<Quadrotor>(const CeOcp<Quadrotor>&, const VecX&, int,
                                                     int);
template RunResult runCeLoop<Quadrotor>(CeController<Quadrotor>&, const Quadrotor&, const VecX&,
                                        const VecX&, const LoopTiming&, const ClosedLoopOptions&);

}  // namespace tubempc
