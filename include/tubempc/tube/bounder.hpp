// The nonlinearity-bounder interface (method sections 2 and 11). A bounder returns Omega(q, Q)
// such that for every (xi, w) in E(q, Q) x E(q_w, Q_w) the linearisation remainder
//   f(xi, w) - f(q, q_w) - A (xi - q) - B (w - q_w)
// lies in E(0, Omega). It is generic in the scalar type so the tube ODE can be
// differentiated through it.
#pragma once
#include <concepts>

#include "tubempc/core/types.hpp"
#include "tubempc/model/system.hpp"

namespace tubempc {

/// A bounder for model M:
///   template <class T> bool omega(const Vec<nx,T>& q, const Mat<nx,nx,T>& Q,
///                                 Mat<nx,nx,T>& Omega) const;
/// returns false where its bound is not valid (Omega is then unspecified), and
///   const char* name() const;
template <class B, class M>
concept NonlinearityBounder = requires(const B& b, const Vec<M::nx>& q, const Mat<M::nx, M::nx>& Q,
                                       Mat<M::nx, M::nx>& Om) {
  { b.template omega<double>(q, Q, Om) } -> std::same_as<bool>;
  { b.name() } -> std::convertible_to<const char*>;
};

/// A bounder for a StateInputGain model (method section 11), whose remainder depends on the
/// centre input u_x and the gain K as well:
///   template <class T> bool omega(const Vec<nx,T>& q, const Mat<nx,nx,T>& Q,
///                                 const Vec<nu,T>& ux, const Mat<nu,nx,T>& K,
///                                 Mat<nx,nx,T>& Omega) const;
template <class B, class M>
concept InputDependentBounder = requires(const B& b, const Vec<M::nx>& q,
                                         const Mat<M::nx, M::nx>& Q, const Vec<M::nu>& ux,
                                         const Mat<M::nu, M::nx>& K, Mat<M::nx, M::nx>& Om) {
  { b.template omega<double>(q, Q, ux, K, Om) } -> std::same_as<bool>;
  { b.name() } -> std::convertible_to<const char*>;
};

/// The bounder a tube of model M needs: Omega(q, Q), or Omega(q, Q, u_x, K) for G(x).
template <class B, class M>
concept TubeBounder = (StateInputGain<M> && InputDependentBounder<B, M>) ||
                      (!StateInputGain<M> && NonlinearityBounder<B, M>);

}  // namespace tubempc
