// The invariant-set LMI (include/tubempc/tube/invariant_lmi.hpp) in DSDP's form
//   maximise b^T y  subject to  C_j - sum_i y_i A_ij >= 0 for every block j,
// with y = (the lower triangle of Q, column by column; then Y row by row; then t when a shape S
// is given) and b = -(the weights of trace(W Q)), or b = e_t with a shape. DSDP stores a block's
// matrices as packed lower triangles (entry (r, c), r >= c, at r (r + 1) / 2 + c) and keeps
// pointers to the arrays it is given, so every array below lives until the solver is destroyed.
#include "tubempc/tube/invariant_lmi.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <deque>

#ifdef TUBEMPC_HAVE_DSDP
extern "C" {
#include <dsdp/dsdp5.h>
}
#endif

namespace tubempc {

bool haveSdpSolver() {
#ifdef TUBEMPC_HAVE_DSDP
  return true;
#else
  return false;
#endif
}

#ifdef TUBEMPC_HAVE_DSDP
namespace {

// One sparse symmetric matrix of a block, as DSDP reads it.
struct Packed {
  std::vector<int> ind;
  std::vector<double> val;
  // Adds v to the symmetric entry (r, c) (and so to (c, r)).
  void add(int r, int c, double v) {
    if (v == 0) return;
    if (r < c) std::swap(r, c);
    const int k = r * (r + 1) / 2 + c;
    for (std::size_t i = 0; i < ind.size(); ++i)
      if (ind[i] == k) {
        val[i] += v;
        return;
      }
    ind.push_back(k);
    val.push_back(v);
  }
  void addSym(const MatXX& S, int offset) {
    for (int c = 0; c < S.cols(); ++c)
      for (int r = c; r < S.rows(); ++r) add(r + offset, c + offset, S(r, c));
  }
  // S += alpha * this matrix (n x n).
  void addTo(MatXX& S, double alpha) const {
    for (std::size_t i = 0; i < ind.size(); ++i) {
      int r = 0;
      while ((r + 1) * (r + 2) / 2 <= ind[i]) ++r;
      const int c = ind[i] - r * (r + 1) / 2;
      S(r, c) += alpha * val[i];
      if (r != c) S(c, r) += alpha * val[i];
    }
  }
};

// DSDP may stop "converged" at a y that violates the LMI (its infeasibility detection works
// through a penalty it does not always report): the blocks are re-assembled at y and their
// smallest eigenvalue checked, relative to the data's scale.
bool feasibleAt(const std::deque<std::vector<Packed>>& data, const std::vector<int>& size,
                const std::vector<double>& y) {
  for (std::size_t j = 0; j < data.size(); ++j) {
    MatXX S = MatXX::Zero(size[j], size[j]), C = S;
    data[j][0].addTo(C, 1.0);
    S = C;
    for (std::size_t i = 0; i < y.size(); ++i) data[j][i + 1].addTo(S, -y[i]);
    const double scale = std::max(1e-12, C.cwiseAbs().maxCoeff());
    const double minEig =
        Eigen::SelfAdjointEigenSolver<MatXX>(S, Eigen::EigenvaluesOnly).eigenvalues().minCoeff();
    if (!(minEig >= -1e-7 * scale)) return false;
  }
  return true;
}

}  // namespace

LmiSolution solveInvariantLmi(const InvariantLmi& p) {
  const int nx = static_cast<int>(p.A.rows()), nu = static_cast<int>(p.G.cols());
  const int nc = static_cast<int>(p.C.cols()), nd = static_cast<int>(p.diagIndex.size());
  const bool scaled = p.S.size() > 0;
  const int nQ = nx * (nx + 1) / 2, m = nQ + nu * nx + (scaled ? 1 : 0), tVar = m - 1;
  // Variables: Q's lower triangle column by column (a >= b), then Y(row, col).
  std::vector<std::pair<int, int>> qVar;
  for (int b = 0; b < nx; ++b)
    for (int a = b; a < nx; ++a) qVar.emplace_back(a, b);
  auto unit = [&](int a, int b) {  // E_ab: the symmetric unit matrix of variable (a, b)
    MatXX E = MatXX::Zero(nx, nx);
    E(a, b) = 1;
    E(b, a) = 1;
    return E;
  };
  const MatXX W = p.W.size() ? p.W : MatXX::Identity(nx, nx);

  // Blocks: 0 Phi, 1..nu the input Schur complements, then one 1 x 1 block per state row and
  // per diagonal bound; with a shape, Q - t S (nx x nx) and t <= tMax (1 x 1) last.
  // data[j][i] is matrix i (0 = C) of block j.
  const int nb = 1 + nu + nc + nd + (scaled ? 2 : 0), jS = nb - 2, jT = nb - 1;
  std::vector<int> size(nb, 1);
  size[0] = nx;
  for (int i = 0; i < nu; ++i) size[1 + i] = nx + 1;
  if (scaled) size[static_cast<std::size_t>(jS)] = nx;
  std::deque<std::vector<Packed>> data;
  for (int j = 0; j < nb; ++j) data.emplace_back(m + 1);

  data[0][0].addSym(-p.M0 - p.margin * MatXX::Identity(nx, nx), 0);
  for (int i = 0; i < nu; ++i) data[1 + i][0].add(0, 0, p.r(i) * p.r(i));
  for (int j = 0; j < nc; ++j) data[1 + nu + j][0].add(0, 0, p.d(j) * p.d(j));
  for (int k = 0; k < nd; ++k) data[1 + nu + nc + k][0].add(0, 0, p.diagBound(k));

  for (int v = 0; v < nQ; ++v) {
    const auto [a, b] = qVar[static_cast<std::size_t>(v)];
    const MatXX E = unit(a, b);
    data[0][1 + v].addSym(p.A * E + E * p.A.transpose() + p.s * E, 0);
    for (int i = 0; i < nu; ++i) data[1 + i][1 + v].addSym(-E, 1);
    for (int j = 0; j < nc; ++j) {
      const double cjE = p.C.col(j).dot(E * p.C.col(j));
      data[1 + nu + j][1 + v].add(0, 0, cjE);
    }
    for (int k = 0; k < nd; ++k)
      if (a == b && a == p.diagIndex[static_cast<std::size_t>(k)])
        data[1 + nu + nc + k][1 + v].add(0, 0, 1.0);
    if (scaled) data[jS][1 + v].addSym(-E, 0);
  }
  if (scaled) {
    data[jS][1 + tVar].addSym(p.S, 0);
    data[jT][0].add(0, 0, p.tMax);
    data[jT][1 + tVar].add(0, 0, 1.0);
  }
  for (int row = 0; row < nu; ++row)
    for (int col = 0; col < nx; ++col) {
      const int v = nQ + row * nx + col;
      MatXX S = MatXX::Zero(nx, nx);  // -(G e_row e_col^T + its transpose)
      S.col(col) -= p.G.col(row);
      S.row(col) -= p.G.col(row).transpose();
      data[0][1 + v].addSym(S, 0);
      data[1 + row][1 + v].add(1 + col, 0, -1.0);
    }

  LmiSolution out;
  DSDP dsdp;
  if (DSDPCreate(m, &dsdp) != 0) return out;
  SDPCone cone;
  int info = DSDPCreateSDPCone(dsdp, nb, &cone);
  for (int j = 0; j < nb && info == 0; ++j) {
    info = SDPConeSetBlockSize(cone, j, size[static_cast<std::size_t>(j)]);
    for (int i = 0; i <= m && info == 0; ++i) {
      Packed& P = data[static_cast<std::size_t>(j)][static_cast<std::size_t>(i)];
      if (P.ind.empty()) continue;
      info = SDPConeSetASparseVecMat(cone, j, i, size[static_cast<std::size_t>(j)], 1.0, 0,
                                     P.ind.data(), P.val.data(), static_cast<int>(P.ind.size()));
    }
  }
  if (scaled)
    info = DSDPSetDualObjective(dsdp, 1 + tVar, 1.0);
  else
    for (int v = 0; v < nQ && info == 0; ++v) {
      const auto [a, b] = qVar[static_cast<std::size_t>(v)];
      info = DSDPSetDualObjective(dsdp, 1 + v, a == b ? -W(a, a) : -(W(a, b) + W(b, a)));
    }
  if (info == 0) info = DSDPSetGapTolerance(dsdp, 1e-8);
  if (info == 0) info = DSDPSetMaxIts(dsdp, 500);
  if (info == 0) info = DSDPSetup(dsdp);
  if (info == 0) info = DSDPSolve(dsdp);
  DSDPTerminationReason reason = DSDP_NUMERICAL_ERROR;
  DSDPSolutionType type = DSDP_PDUNKNOWN;
  std::vector<double> y(static_cast<std::size_t>(m), 0.0);
  if (info == 0) {
    DSDPStopReason(dsdp, &reason);
    DSDPGetSolutionType(dsdp, &type);
    DSDPGetY(dsdp, y.data(), m);
    DSDPGetIts(dsdp, &out.iterations);
  }
  DSDPDestroy(dsdp);
  if (info != 0) return out;
  if (type == DSDP_INFEASIBLE || type == DSDP_UNBOUNDED) {
    out.status = LmiStatus::Infeasible;
    return out;
  }
  out.Q = MatXX::Zero(nx, nx);
  for (int v = 0; v < nQ; ++v) {
    const auto [a, b] = qVar[static_cast<std::size_t>(v)];
    out.Q(a, b) = out.Q(b, a) = y[static_cast<std::size_t>(v)];
  }
  out.Y = MatXX::Zero(nu, nx);
  for (int row = 0; row < nu; ++row)
    for (int col = 0; col < nx; ++col)
      out.Y(row, col) = y[static_cast<std::size_t>(nQ + row * nx + col)];
  if (scaled) out.t = y[static_cast<std::size_t>(tVar)];
  const bool finite = out.Q.allFinite() && out.Y.allFinite();
  if (!finite || !(reason == DSDP_CONVERGED || reason == DSDP_UPPERBOUND))
    out.status = LmiStatus::SolverFailed;
  else
    out.status = feasibleAt(data, size, y) ? LmiStatus::Ok : LmiStatus::Infeasible;
  return out;
}
#else
LmiSolution solveInvariantLmi(const InvariantLmi&) {
  LmiSolution out;
  out.status = LmiStatus::Unavailable;
  return out;
}
#endif

}  // namespace tubempc
