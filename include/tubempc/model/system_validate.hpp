// Implementation of validate(SystemData) (declared in system.hpp).
#pragma once
#include <Eigen/Eigenvalues>
#include <sstream>

#include "tubempc/core/error.hpp"
#include "tubempc/model/system.hpp"

namespace tubempc {

namespace detail {
template <class D>
void requireFinite(const Eigen::MatrixBase<D>& m, const std::string& name) {
  for (Eigen::Index j = 0; j < m.cols(); ++j)
    for (Eigen::Index i = 0; i < m.rows(); ++i)
      if (!std::isfinite(m(i, j))) {
        std::ostringstream os;
        os << name << ": entry (" << i << ", " << j << ") is not a finite number";
        throw InvalidInput(os.str());
      }
}

/// Throws unless Q is symmetric (to 1e-9 relative) with eigenvalues >= -tol * |Q|
/// (semidefinite) or > tol * |Q| (definite).
template <int N>
void requireSymmetricPsd(const Mat<N, N>& Q, const std::string& name, bool definite) {
  requireFinite(Q, name);
  const double scale = std::max(1.0, Q.cwiseAbs().maxCoeff());
  if ((Q - Q.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale)
    throw InvalidInput(name + ": matrix is not symmetric");
  Eigen::SelfAdjointEigenSolver<Mat<N, N>> es(Q, Eigen::EigenvaluesOnly);
  const double lmin = es.eigenvalues().minCoeff();
  if (definite ? !(lmin > 1e-12 * scale) : lmin < -1e-12 * scale) {
    std::ostringstream os;
    os << name << ": matrix is not positive " << (definite ? "definite" : "semidefinite")
       << " (smallest eigenvalue " << lmin << ")";
    throw InvalidInput(os.str());
  }
}
}  // namespace detail

template <int NX, int NU, int NW>
void validate(const SystemData<NX, NU, NW>& s, const std::string& who) {
  detail::requireFinite(s.G, who + ".G");
  for (int i = 0; i < NU; ++i) {
    if (std::isnan(s.U.lo(i)) || std::isnan(s.U.hi(i)))
      throw InvalidInput(who + ".U: bound " + std::to_string(i) + " is NaN");
    if (!(s.U.lo(i) <= s.U.hi(i))) {
      std::ostringstream os;
      os << who << ".U: lo[" << i << "] = " << s.U.lo(i) << " > hi[" << i << "] = " << s.U.hi(i);
      throw InvalidInput(os.str());
    }
  }
  if (s.X.C.cols() != s.X.c.size()) {
    std::ostringstream os;
    os << who << ".X: C has " << s.X.C.cols() << " columns but c has " << s.X.c.size()
       << " entries";
    throw InvalidInput(os.str());
  }
  detail::requireFinite(s.X.C, who + ".X.C");
  detail::requireFinite(s.X.c, who + ".X.c");
  for (int i = 0; i < s.X.count(); ++i)
    if (s.X.C.col(i).norm() == 0.0)
      throw InvalidInput(who + ".X: constraint " + std::to_string(i) + " has a zero normal C_i");
  detail::requireFinite(s.W.q, who + ".W.q");
  detail::requireSymmetricPsd(s.W.Q, who + ".W.Q", false);
}

template <InputAffineModel M>
void checkStateGain(const M& m) {
  if constexpr (StateInputGain<M>)
    if (m.system().G.cwiseAbs().maxCoeff() != 0.0)
      throw InvalidInput(std::string(M::kName) +
                         ".G: a model with inputGain(x) must leave SystemData::G zero (its "
                         "G(x) is the input gain; a nonzero G would be ignored)");
}

}  // namespace tubempc
