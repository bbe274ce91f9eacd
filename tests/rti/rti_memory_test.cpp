// RtiMemory and RtiWorkspace hold what rtiDoubles() says: the memory estimate of a run
// (scenario/resource_limits.hpp) counts the RTI's storage by that function, so it must match
// what the constructors allocate, byte for byte, for every shape of problem.
#include "tubempc/rti/rti_memory.hpp"

#include <gtest/gtest.h>

#include <cstddef>

#include "alloc_counter.hpp"

using namespace tubempc;
using tubempc::testing::AllocationScope;

namespace {

OcpDims dims(int nx, int nu, int N, int steps, int nr, int nh, int nru, int nrT, int nhT) {
  OcpDims d;
  d.nx = nx;
  d.nu = nu;
  d.N = N;
  d.steps = steps;
  d.dt = 0.1;
  d.nr = nr;
  d.nh = nh;
  d.nru = nru;
  d.nrT = nrT;
  d.nhT = nhT;
  return d;
}

// The bytes the constructors request beyond the counted doubles: the buffers of the
// std::vector<VecX> / <RowMat> members and the one prototype element each assign() copies.
std::size_t overhead(const RtiDims& d) {
  const std::size_t nx = d.ocp.nx, nu = d.ocp.nu, N = d.ocp.N, nodes = d.nodes;
  const std::size_t nz = nx + nu, nU = d.nU;
  const std::size_t vecs = 2 * (N + 1) + 2 * N + nodes + (N + 1) + N;
  const std::size_t mats = nodes + (N + 1);
  const std::size_t prototypes = 8 * (2 * nx + 2 * nu) + 8 * (3 * nx + nx * nz + nx * (nx + nU));
  return vecs * sizeof(VecX) + mats * sizeof(RtiWorkspace::RowMat) + prototypes;
}

}  // namespace

TEST(RtiMemory, RtiDoublesCountsWhatTheConstructorsAllocate) {
  const OcpDims shapes[] = {
      dims(10, 4, 6, 3, 10, 24, 0, 10, 14),   // the quadrotor's CE problem (a slack input)
      dims(65, 35, 6, 2, 13, 50, 35, 10, 9),  // a tube problem's size
      dims(2, 1, 10, 2, 3, 4, 1, 2, 0),       // the pendulum's
      dims(3, 1, 1, 1, 0, 0, 0, 0, 0),        // no residuals, no constraints
  };
  for (const OcpDims& o : shapes) {
    const RtiDims d(o);
    std::size_t bytes = 0;
    {
      AllocationScope scope;
      const RtiMemory mem(d, 0.5);
      const RtiWorkspace ws(d);
      bytes = scope.bytes();
      EXPECT_EQ(mem.nodes.size(), static_cast<std::size_t>(o.N + 1));
      EXPECT_EQ(ws.pulled.rows(), d.rows);
    }
    const double counted = 8 * rtiDoubles(d) + static_cast<double>(overhead(d));
    EXPECT_EQ(static_cast<double>(bytes), counted) << "nx " << o.nx << " nu " << o.nu;
  }
}

// The counter itself sees a byte of a matrix more (an Eigen temporary would show the same way).
TEST(RtiMemory, TheByteCounterSeesAnAllocation) {
  AllocationScope scope;
  const MatXX m = MatXX::Zero(7, 3);
  EXPECT_EQ(scope.bytes(), 8u * 21u);
  EXPECT_EQ(m.size(), 21);
}
