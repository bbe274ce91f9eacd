// Dense dual active-set QP solver (Goldfarb-Idnani) for real-time MPC. Problem, options and
// sign conventions: dense_qp.hpp; algorithm and timings: docs/qp.md.
//
// Real-time contract: the constructor allocates every workspace; prepare() and solve()
// allocate nothing, throw nothing and print nothing (tests/qp/qp_alloc_test.cpp proves it).
#pragma once
#include <cstdint>
#include <vector>

#include "tubempc/qp/dense_qp.hpp"

namespace tubempc {

class DenseQpSolver {
 public:
  using Solution = QpSolution;

  /// Sizes every workspace for problems with nv variables and nc general constraints.
  DenseQpSolver(int nv, int nc, QpOptions options = {});

  /// Solves qp (sizes must match the constructor) into sol. With options().warmStart, starts
  /// from the active set of the last Optimal solve or of setWarmStart(); otherwise (or when
  /// none is stored) starts from the unconstrained minimiser. Never allocates. Returns
  /// InvalidInput, leaving x, y and the sets untouched, if qp or sol has other sizes.
  /// A solve() right after prepare(qp) reuses that preparation (see prepare()).
  QpStatus solve(const DenseQp& qp, QpSolution& sol);

  /// Preparation phase (docs/qp.md, "Preparation and feedback"): does the part of the next
  /// solve(qp) that depends on H and A only: their checks, the factorisation and the factor
  /// of the warm-start working set (equalities and stored active set). The next solve() of
  /// the same object qp then only runs the active-set steps from there, with the result it
  /// would have had without prepare(), bit for bit. Between the two only g and the bounds
  /// may change: solve() checks H (bitwise), the rows of A in the prepared working set and
  /// which bounds are finite or equalities, and prepares afresh if any differ; the other rows
  /// of A must be unchanged (their norms scale the violations). One solve() consumes it.
  QpPrepareStatus prepare(const DenseQp& qp);
  /// True while a preparation waits for its solve().
  bool isPrepared() const { return prepared_; }

  /// Uses sol's boundSet / constrSet as the next warm start (e.g. after shifting a horizon).
  /// Ignored if sol has other sizes. Rows whose side no longer exists are skipped.
  void setWarmStart(const QpSolution& sol);
  /// Forgets the stored active set: the next solve starts cold.
  void clearWarmStart() {
    haveWarm_ = false;
    prepared_ = false;
  }
  bool hasWarmStart() const { return haveWarm_; }

  const QpInfo& info() const { return info_; }
  const QpOptions& options() const { return opt_; }
  void setOptions(const QpOptions& o) {
    opt_ = o;
    prepared_ = false;
  }
  int nv() const { return n_; }
  int nc() const { return nc_; }

 private:
  QpStatus run(const DenseQp& qp);
  bool sizesMatch(const DenseQp& qp) const;
  bool checkMatrices(const DenseQp& qp);  // H and A finite; sets rowNorm_
  QpStatus checkVectors(const DenseQp& qp) const;
  bool preparedFor(const DenseQp& qp) const;
  std::uint8_t startRole(const DenseQp& qp, int k) const;
  bool factorize(const MatXX& H);
  bool sameHessian(const MatXX& H) const;
  void findCoupled(const MatXX& H);
  bool factorBlock(const MatXX& H, double pivotMin);
  void resetJ();
  void hessianTimesX(const MatXX& H);
  void loadNormal(const DenseQp& qp, int k, int sign);
  void computeD(int k, int sign);
  bool dependent() const;
  void addActive(int k, int sign, bool equality, double u, double b);
  void dropActive(int j, double* w = nullptr);  // w: n entries rotated with J's columns
  void forwardSolveRT(const VecX& b);           // v_ = R^-T b
  void eqpPrimal(VecX& xo);                     // x of the working-set QP from v_ and w_ = J^T g
  void eqpMultipliers();
  void solveEqp(const VecX& gv, const VecX& bv, VecX& xo, VecX& uo);
  void addStartSet(const DenseQp& qp);
  void finishStartSet(const DenseQp& qp);
  void refine(const DenseQp& qp);
  bool computeResiduals(const DenseQp& qp);  // needs computeStationarity() at x_ first
  void computeStationarity(const DenseQp& qp);
  void backSolveR(VecX& y) const;
  void writeSolution(const DenseQp& qp, QpSolution& sol) const;
  double lower(const DenseQp& qp, int k) const { return k < n_ ? qp.lb(k) : qp.lbA(k - n_); }
  double upper(const DenseQp& qp, int k) const { return k < n_ ? qp.ub(k) : qp.ubA(k - n_); }

  int n_, nc_;
  QpOptions opt_;
  QpInfo info_;

  // Factors: H = L L^T and J = L^-T Q with J^T N = [R; 0] for the active normals N.
  // H's structure (docs/qp.md, "Structure of H"): the coupled indices blk_ (ascending) have
  // off-diagonal entries, the others only a diagonal. L_ holds the Cholesky factor of the
  // block H(blk_, blk_) in its leading nb_ x nb_ corner, jd_ 1 / sqrt(H_ii) of the other
  // indices. resetJ() builds the initial J = L^-T from them (Jb_: the block's part when
  // nb_ < n), so a solve on an unchanged H (Hlast_, bitwise) skips the Cholesky.
  MatXX L_, J_, Jb_, R_, Hlast_;
  VecX jd_;
  std::vector<int> blk_;
  std::vector<std::uint8_t> coupled_;
  int nb_ = 0;
  bool factorValid_ = false;  // Jb_, jd_ and blk_ belong to Hlast_ and the two options below
  double factorPdTol_ = 0;
  bool factorStructure_ = true;
  int q_ = 0;  // active (working-set) size
  VecX d_, z_, r_, np_, x_, u_, bAct_, w_, v_, tmp_, dx_, du_, res_, rp_, hx_, aty_;
  VecX s_, rowNorm_;         // A x and |A_k| per general row
  bool sAtX_ = false;        // s_ = A x_ for the current x_ (reused by the final checks)
  double statScale_ = 1;     // max(1, |Hx|, |g|, |A^T y|) of the last computeStationarity()
  std::vector<int> actIdx_;  // constraint id per working-set slot
  std::vector<std::int8_t> actSign_;  // +1: lower side (a^T x >= l), -1: upper side
  std::vector<std::uint8_t> actEq_;   // equality slots never leave the working set
  std::vector<ActiveSide> side_;      // per constraint id (bounds then rows)
  std::vector<ActiveSide> warm_;      // warm-start guess per constraint id
  bool haveWarm_ = false;
  bool haveIterate_ = false;  // x_ is a solver iterate (not a rejected input)

  // Preparation (prepare()): J_, R_ and the slots hold the start set's factor for prepQp_.
  // role_ records per constraint id what addStartSet() made of it (startRole()), so that
  // solve() can tell whether the new bounds would have built the same set; Aw_ keeps the
  // rows of A in that set (column j: slot j's row, if general).
  bool prepared_ = false;
  const DenseQp* prepQp_ = nullptr;
  int prepQ_ = 0, prepWarmCount_ = 0;
  std::vector<std::uint8_t> role_;
  MatXX Aw_;
};

}  // namespace tubempc
