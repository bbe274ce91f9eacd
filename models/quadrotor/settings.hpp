// The paper's controller settings for the quadrotor task (method section 7): certainty-
// equivalent MPC with T = 1.2 s, N = 6, and tube MPC with T = 0.6 s, N = 3, both with 3 RK4
// steps per interval, P on the positions and the input weight R = 1e-2 I on u - u_hover
// (the smallest regularisation that makes the condensed QP well posed).
#pragma once
#include "quadrotor/task.hpp"
#include "tubempc/ocp/ce_ocp.hpp"
#include "tubempc/ocp/tube_ocp.hpp"

namespace tubempc {

inline CeOcpSettings quadrotorCeSettings(const Quadrotor& m, const QuadrotorTask& task = {}) {
  CeOcpSettings s;
  s.N = 6;
  s.steps = 3;
  s.dt = 0.2;
  s.xref = task.xref;
  s.uref = m.hoverInput();
  s.Pdiag = task.Pdiag;
  s.Rdiag = VecX::Constant(3, 1e-2);
  return s;
}

inline TubeOcpSettings quadrotorTubeSettings(const Quadrotor& m, const QuadrotorTask& task = {}) {
  TubeOcpSettings s;
  s.N = 3;
  s.steps = 3;
  s.dt = 0.2;
  s.xref = task.xref;
  s.uref = m.hoverInput();
  s.Pdiag = task.Pdiag;
  s.Rdiag = VecX::Constant(3, 1e-2);
  return s;
}

}  // namespace tubempc
