// The paper's quadrotor task (method section 6, Table I): fly from x0 to the hover point
// x_ref next to the wall x1 <= 4, with the position weight P.
#pragma once
#include "quadrotor/quadrotor.hpp"

namespace tubempc {

struct QuadrotorTask {
  Vec<10> x0 = (Vec<10>() << 0, 2, 0, 0, 0, 0, 0, 0, 0, 0).finished();
  Vec<10> xref = (Vec<10>() << 3, 3, 10, 0, 0, 0, 0, 0, 0, 0).finished();
  Vec<10> Pdiag = (Vec<10>() << 1, 1, 1, 0, 0, 0, 0, 0, 0, 0).finished();
};

}  // namespace tubempc
