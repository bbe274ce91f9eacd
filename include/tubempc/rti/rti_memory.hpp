// The real-time iteration's data, split the way acados splits a solver: dimensions (RtiDims,
// derived once from the problem's OcpDims), options (rti_options.hpp), memory (RtiMemory: what
// one RTI hands the next) and workspace (RtiWorkspace: what one RTI recomputes from scratch).
// Both are sized here, at construction, and nowhere else; rtiDoubles() counts what they hold,
// for the memory estimate of a run (sim/memory_estimate.hpp) and for the test that keeps the
// count equal to what the constructors allocate (tests/rti).
#pragma once
#include <algorithm>
#include <vector>

#include "tubempc/integrator/rk4_sensitivity.hpp"
#include "tubempc/ocp/ocp.hpp"

namespace tubempc {

/// The sizes of an RtiSolver, derived from its problem's OcpDims.
struct RtiDims {
  OcpDims ocp;
  int nU = 0;     ///< stacked controls, N nu: the QP's variables
  int nc = 0;     ///< QP constraint rows: nh at every integrator node, nhT at the end
  int nodes = 0;  ///< integrator nodes, N (steps + 1)
  int rows = 0;   ///< the most rows of one node quantity (residuals or constraints), >= 1

  RtiDims() = default;
  explicit RtiDims(const OcpDims& d)
      : ocp(d),
        nU(d.N * d.nu),
        nc(d.N * (d.steps + 1) * d.nh + d.nhT),
        nodes(d.N * (d.steps + 1)),
        rows(std::max({d.nr, d.nh, d.nrT, d.nhT, 1})) {}
  /// The leading dimension of a condensed block [Mx_k Mu_k].
  Eigen::Index ldCondensed() const { return ocp.nx + nU; }
};

/// Damped BFGS (RtiOptions::hessian = Bfgs): the matrix over dU, the last step and the change
/// of the condensed Lagrangian's gradient (gradientOld -> gradientNew, with the QP's constraint
/// multipliers), hessianStep = hessian step.
struct RtiBfgs {
  bool started = false;   ///< hessian holds an estimate
  bool havePair = false;  ///< a step since the last update
  MatXX hessian;
  VecX gradientOld, gradientNew, step, gradientChange, hessianStep, multipliers;
};

/// What one RTI hands the next: the linearisation point (shooting nodes and controls), the
/// point a line search started from, the trust radius and the BFGS estimate.
struct RtiMemory {
  std::vector<VecX> nodes, controls;
  std::vector<VecX> savedNodes, savedControls;
  double trustRadius = 0;
  RtiBfgs bfgs;

  RtiMemory() = default;
  RtiMemory(const RtiDims& d, double radius) : trustRadius(radius) {
    const int nx = d.ocp.nx, nu = d.ocp.nu, N = d.ocp.N;
    nodes.assign(N + 1, VecX::Zero(nx));
    controls.assign(N, VecX::Zero(nu));
    savedNodes.assign(N + 1, VecX::Zero(nx));
    savedControls.assign(N, VecX::Zero(nu));
    bfgs.hessian = MatXX::Zero(d.nU, d.nU);
    for (VecX* v : {&bfgs.gradientOld, &bfgs.gradientNew, &bfgs.step, &bfgs.gradientChange,
                    &bfgs.hessianStep})
      *v = VecX::Zero(d.nU);
    bfgs.multipliers = VecX::Zero(d.nc);
  }
  /// The doubles the constructor allocates.
  static double doubles(const RtiDims& d) {
    const double nx = d.ocp.nx, nu = d.ocp.nu, N = d.ocp.N, nU = d.nU;
    return 2 * ((N + 1) * nx + N * nu) + nU * nU + 5 * nU + d.nc;
  }
};

/// What one RTI recomputes: every integrator node and its sensitivity, the condensed blocks,
/// the node evaluations, the QP's dx_0 terms and the scratch of the pull-backs and costs.
struct RtiWorkspace {
  using RowMat = Rk4Sensitivity::RowMat;
  /// Integrator node n = k (steps + 1) + s of interval k and its sensitivity d x_n / d(x_k,
  /// u_k), row-major like the integrator's stages (no copy per step).
  std::vector<VecX> gridStates;
  std::vector<RowMat> gridSensitivities;
  /// Condensing, dx_k = Mx_k dx_0 + Mu_k dU + e_k: condensed[k] = [Mx_k Mu_k] (row-major: its
  /// rows are what the pull-backs sum), offsets[k] = e_k; gaps[k], the multiple-shooting gap
  /// of interval k.
  std::vector<RowMat> condensed;
  std::vector<VecX> offsets, gaps;
  NodeEval node, terminal;
  /// The QP's dx_0 terms: g = gradient0 + gradientX0 dx_0, bounds lower0/upper0 - constraintX0
  /// dx_0.
  MatXX gradientX0, constraintX0;
  VecX gradient0, lower0, upper0;
  /// One node quantity's rows pulled back onto (dx_0, dU): pulled = [d/dx_0, d/dU]
  /// (row-major), pulledOffset = the part from e_k; rowSensitivity = one row's J_x S_n.
  RowMat pulled;
  VecX pulledOffset, rowSensitivity;
  /// A smooth cost term's rows dz = (dx, du) of a node in (dx_0, dU), and H times them.
  MatXX smoothU, smoothX0, smoothHU, smoothHX0;
  VecX smoothOffset, smoothHOffset, smoothGradient;
  /// The control residuals of one interval and their Jacobian.
  VecX controlResidual;
  MatXX controlJacobian;
  /// The embedding offset dx_0, the embedded measurement and a rollout's running state.
  VecX dx0, embedded, rolloutState;
  /// The nonzeros of two rows of J (columns, values) and of one row's state part; the rows
  /// with a nonzero Jacobian, which the least squares read (leastSquaresRows of them).
  std::vector<int> rowColumns, stateColumns;
  std::vector<double> rowValues, stateValues;
  Eigen::ArrayXi listedRows;
  int leastSquaresRows = 0;

  RtiWorkspace() = default;
  explicit RtiWorkspace(const RtiDims& d) {
    const OcpDims& o = d.ocp;
    const int nx = o.nx, nu = o.nu, N = o.N, S = o.steps;
    gridStates.assign(d.nodes, VecX::Zero(nx));
    gridSensitivities.assign(d.nodes, RowMat::Zero(nx, nx + nu));
    // Each interval's first sensitivity is [I 0] (the RK4 steps write the later ones only).
    for (int k = 0; k < N; ++k) gridSensitivities[k * (S + 1)].leftCols(nx).setIdentity();
    // [Mx_0 Mu_0] = [I 0] for good; the columns of later controls stay zero.
    condensed.assign(N + 1, RowMat::Zero(nx, nx + d.nU));
    condensed[0].leftCols(nx).setIdentity();
    offsets.assign(N + 1, VecX::Zero(nx));
    gaps.assign(N, VecX::Zero(nx));
    node = NodeEval(nx, nu, o.nr, o.nh);
    terminal = NodeEval(nx, nu, o.nrT, o.nhT);
    gradientX0 = MatXX::Zero(d.nU, nx);
    gradient0 = VecX::Zero(d.nU);
    constraintX0 = MatXX::Zero(d.nc, nx);
    lower0 = VecX::Zero(d.nc);
    upper0 = VecX::Zero(d.nc);
    pulled = RowMat::Zero(d.rows, nx + d.nU);
    pulledOffset = VecX::Zero(d.rows);
    rowSensitivity = VecX::Zero(nx + nu);
    smoothU = MatXX::Zero(nx + nu, d.nU);
    smoothX0 = MatXX::Zero(nx + nu, nx);
    smoothHU = MatXX::Zero(nx + nu, d.nU);
    smoothHX0 = MatXX::Zero(nx + nu, nx);
    smoothOffset = VecX::Zero(nx + nu);
    smoothHOffset = VecX::Zero(nx + nu);
    smoothGradient = VecX::Zero(nx + nu);
    controlResidual = VecX::Zero(o.nru);
    controlJacobian = MatXX::Zero(o.nru, nu);
    dx0 = VecX::Zero(nx);
    embedded = VecX::Zero(nx);
    rolloutState = VecX::Zero(nx);
    rowColumns.assign(2 * nx, 0);  // two rows: pullBack compares a row with the previous
    rowValues.assign(2 * nx, 0.0);
    stateColumns.assign(nx, 0);
    stateValues.assign(nx, 0.0);
    listedRows = Eigen::ArrayXi::Zero(d.rows);
  }
  /// The doubles (and ints, counted as doubles) the constructor allocates.
  static double doubles(const RtiDims& d) {
    const OcpDims& o = d.ocp;
    const double nx = o.nx, nu = o.nu, nz = nx + nu, N = o.N, nU = d.nU;
    auto nodeEval = [&](double nr, double nh) {
      return nr * (1 + nz) + nz * (1 + nz) + nh * (3 + nz);
    };
    return d.nodes * (nx + nx * nz) + (N + 1) * nx * (nx + nU) + (2 * N + 1) * nx +
           nodeEval(o.nr, o.nh) + nodeEval(o.nrT, o.nhT) + nU * nx + nU + d.nc * (nx + 2) +
           d.rows * (nx + nU + 1) + nz + 2 * nz * (nU + nx) + 3 * nz + o.nru * (1 + nu) + 3 * nx +
           3 * nx + (3 * nx + d.rows) / 2;  // the int vectors count half
  }
};

/// The doubles an RtiSolver holds outside its QP solver and integrator: memory and workspace.
inline double rtiDoubles(const RtiDims& d) {
  return RtiMemory::doubles(d) + RtiWorkspace::doubles(d);
}

}  // namespace tubempc
