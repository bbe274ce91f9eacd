// Continuous algebraic Riccati (CARE) and Lyapunov solvers for the offline set-up of the tube
// (LQR terminal cost, ancillary gain and ellipsoid initial guesses). See docs/riccati.md.
//
// These are set-up-time routines: they allocate freely, but they never throw and never abort
// on bad data; every failure is reported through the return value.
#pragma once
#include <Eigen/Core>

namespace tubempc {

enum class CareStatus {
  Ok,               ///< stabilising solution found, relative residual <= 1e-10
  NotStabilizable,  ///< no stabilising solution: an uncontrollable unstable mode, Hamiltonian
                    ///< eigenvalues on the imaginary axis, or a P beyond double precision
  InvalidInput,     ///< NaN/Inf, wrong sizes, R not symmetric PD, Q not symmetric PSD
  NotConverged,     ///< a stabilising P was found but its residual stayed above 1e-10
};

/// Short name of the status ("ok", "not-stabilizable", "invalid-input", "not-converged").
const char* to_string(CareStatus s);

struct CareResult {
  CareStatus status = CareStatus::InvalidInput;
  /// The stabilising solution (symmetric PSD). Set for Ok and NotConverged; 0x0 otherwise.
  Eigen::MatrixXd P;
  /// ||A^T P + P A - P G P + Q||_F / (||Q||_F + 2 ||P A||_F + ||P G P||_F), G = B R^-1 B^T.
  /// +infinity when no P is returned.
  double residual = 0.0;
  /// Matrix-sign iterations plus Newton-Kleinman refinement steps.
  int iterations = 0;
};

/// Solves A^T P + P A - P B R^-1 B^T P + Q = 0 for the stabilising P (A - B R^-1 B^T P Hurwitz).
/// A: n x n, B: n x m, Q: n x n symmetric PSD, R: m x m symmetric PD, n, m >= 1.
/// Symmetry is checked to a relative tolerance of 1e-10 and then enforced.
CareResult solveCare(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                     const Eigen::MatrixXd& R);

/// Solves A^T X + X A + Q = 0 (Bartels-Stewart on the real Schur form of A, plus iterative
/// refinement). The solution is unique iff no two eigenvalues of A sum to zero; it is PSD when
/// A is Hurwitz and Q is PSD. Returns false (X left untouched) on non-finite input, wrong sizes,
/// an empty A, or a (numerically) singular Lyapunov operator. Q need not be symmetric; if it is,
/// X is returned exactly symmetric.
bool solveLyapunov(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q, Eigen::MatrixXd& X);

/// True iff A is square, finite and every eigenvalue has real part < -margin (a 0x0 A is
/// vacuously Hurwitz).
bool isHurwitz(const Eigen::MatrixXd& A, double margin = 0.0);

}  // namespace tubempc
