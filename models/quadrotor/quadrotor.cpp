#include "quadrotor/quadrotor.hpp"

#include "tubempc/core/error.hpp"

namespace tubempc {

Quadrotor::Quadrotor(const QuadrotorParams& p) : p_(p) {
  if (p.Qw.size() != nw) throw InvalidInput("quadrotor: Qw must have 3 entries");
  sys_.G.setZero();
  sys_.G(5, 2) = p.kT;
  sys_.G(8, 0) = p.n0;
  sys_.G(9, 1) = p.n0;
  sys_.U.lo = Vec<nu>(-p.tiltLimit, -p.tiltLimit, 0.0);
  sys_.U.hi = Vec<nu>(p.tiltLimit, p.tiltLimit, 2.0 * p.g);
  sys_.X.C = MatX<nx>::Zero(nx, 1);
  sys_.X.C(0, 0) = 1.0;
  sys_.X.c = VecX::Constant(1, p.wall);
  sys_.W.q.setZero();
  sys_.W.Q = Vec<nw>(p.Qw).asDiagonal();
  validate(sys_, kName);
  for (double v : {p.d0, p.d1, p.n0, p.kT, p.g, p.tiltLimit})
    if (!(std::isfinite(v) && v > 0.0))
      throw InvalidInput("quadrotor: parameters d0, d1, n0, kT, g, tiltLimit must be positive");
}

}  // namespace tubempc
