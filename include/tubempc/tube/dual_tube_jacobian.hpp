// The Jacobian of the tube ODE z' = F(z, v) for a StateInputGain model (method section 11),
// by forward-mode dual numbers over TubeDynamics::rhs, kChunk directions of (z, v) per pass.
// The structured TubeJacobian (tube/tube_jacobian.hpp) rests on the constant G: dq'/du_x = G,
// Omega independent of u_x and K. With G(x) every entry may depend on every input (Omega
// through sqrt(K Q K^T)), so this is the definition of the Jacobian, evaluated exactly. The
// value zdot is rhs<double>'s, so integrators see one function with or without J. Same
// interface as TubeJacobian; fixed size, no allocation in eval().
#pragma once
#include <algorithm>

#include "tubempc/model/dual.hpp"
#include "tubempc/tube/tube_dynamics.hpp"

namespace tubempc {

template <class Dyn>
class DualTubeJacobian {
 public:
  static constexpr int nz = Dyn::nz, nv = Dyn::nv, nin = nz + nv;
  static constexpr int kChunk = 8;  ///< dual directions per pass

  explicit DualTubeJacobian(const Dyn& dyn) : dyn_(dyn) {}

  /// Nothing to trace: the interface of TubeJacobian.
  bool fixBounderPattern(const Vec<nz>&) { return true; }
  const Dyn& tubeDynamics() const { return dyn_; }

  /// Every entry may be nonzero (a superset, as sparsity patterns may be).
  Eigen::MatrixXd sparsity(const Vec<nz>&) const { return Eigen::MatrixXd::Ones(nz, nin); }

  /// zdot = F(z, v) and J = [dF/dz dF/dv]. False where F is undefined.
  bool eval(const Vec<nz>& z, const Vec<nv>& v, Vec<nz>& zdot,
            Eigen::Ref<Eigen::MatrixXd> J) const {
    eigen_assert(J.rows() == nz && J.cols() == nin);
    if (!dyn_.template rhs<double>(z, v, zdot)) return false;
    using D = Dual<double, kChunk>;
    for (int c0 = 0; c0 < nin; c0 += kChunk) {
      Vec<nz, D> zd, out;
      Vec<nv, D> vd;
      for (int i = 0; i < nz; ++i) zd(i) = D(z(i));
      for (int i = 0; i < nv; ++i) vd(i) = D(v(i));
      const int n = std::min(kChunk, nin - c0);
      for (int k = 0; k < n; ++k) {
        const int c = c0 + k;
        (c < nz ? zd(c) : vd(c - nz)).d[k] = 1.0;
      }
      if (!dyn_.template rhs<D>(zd, vd, out)) return false;
      for (int k = 0; k < n; ++k)
        for (int i = 0; i < nz; ++i) J(i, c0 + k) = out(i).d[k];
    }
    return true;
  }

 private:
  Dyn dyn_;
};

}  // namespace tubempc
