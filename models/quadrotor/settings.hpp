// The paper's controller settings for the quadrotor task (method section 7): certainty-
// equivalent MPC with T = 1.2 s, N = 6, and tube MPC with T = 0.6 s, N = 3, both with 3 RK4
// steps per interval, P on the positions and the input weight R = 1e-2 I on u - u_hover
// (the smallest regularisation that makes the condensed QP well posed).
#pragma once
#include "quadrotor/task.hpp"
#include "tubempc/ocp/ce_ocp.hpp"
#include "tubempc/ocp/tube_ocp.hpp"

namespace tubempc {

// The fields both OCPs share; they differ only in N.
template <class Settings>
Settings quadrotorPaperSettings(const Quadrotor& m, const QuadrotorTask& task, int N) {
  Settings s;
  s.N = N;
  s.steps = 3;
  s.dt = 0.2;
  s.xref = task.xref;
  s.uref = m.hoverInput();
  s.Pdiag = task.Pdiag;
  s.Rdiag = VecX::Constant(3, 1e-2);
  return s;
}

inline CeOcpSettings quadrotorCeSettings(const Quadrotor& m, const QuadrotorTask& task = {}) {
  return quadrotorPaperSettings<CeOcpSettings>(m, task, 6);
}

inline TubeOcpSettings quadrotorTubeSettings(const Quadrotor& m, const QuadrotorTask& task = {}) {
  return quadrotorPaperSettings<TubeOcpSettings>(m, task, 3);
}

}  // namespace tubempc
