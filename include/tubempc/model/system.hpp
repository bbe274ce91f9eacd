// The constant data of an input-affine system  x' = f(x, w) + G u  (method section 1), or
// x' = f(x, w) + G(x) u for a model that defines its input gain (method section 11):
// input box U, polytopic state constraints X = { x : C^T x <= c }, disturbance set
// W = E(q_w, Q_w). Every model owns one SystemData and exposes it as `system()`.
// "method" = docs/method.md, the project's method page.
#pragma once
#include <concepts>
#include <string>

#include "tubempc/core/ellipsoid.hpp"
#include "tubempc/core/types.hpp"

namespace tubempc {

/// Box input constraints lo <= u <= hi.
template <int NU>
struct InputBox {
  Vec<NU> lo = Vec<NU>::Constant(-INFINITY);
  Vec<NU> hi = Vec<NU>::Constant(INFINITY);
};

/// Polytopic state constraints C_i^T x <= c_i, i = 1..nc (C is nx x nc, method section 1).
template <int NX>
struct StateConstraints {
  MatX<NX> C = MatX<NX>(NX, 0);
  VecX c = VecX(0);
  int count() const { return static_cast<int>(C.cols()); }
};

template <int NX, int NU, int NW>
struct SystemData {
  Mat<NX, NU> G = Mat<NX, NU>::Zero();  ///< constant input matrix (zero with a G(x))
  InputBox<NU> U;                       ///< input box
  StateConstraints<NX> X;               ///< state constraints
  Ellipsoid<NW> W;                      ///< disturbance set E(q_w, Q_w)
};

/// Throws InvalidInput naming the offending item: non-finite numbers, lo > hi,
/// mismatched constraint sizes, Q_w not symmetric positive semidefinite.
/// `who` prefixes the messages (e.g. the model name).
template <int NX, int NU, int NW>
void validate(const SystemData<NX, NU, NW>& s, const std::string& who);

/// An input-affine model: compile-time sizes, a right-hand side generic in the scalar
/// type (so it can be differentiated automatically) and its constant system data.
///   static constexpr int nx, nu, nw;
///   template <class T> void f(const Vec<nx,T>& x, const Vec<nw,T>& w, Vec<nx,T>& out) const;
///   const SystemData<nx,nu,nw>& system() const;
///   static constexpr const char* kName;
template <class M>
concept InputAffineModel = requires(const M& m, const Vec<M::nx>& x, const Vec<M::nw>& w,
                                    Vec<M::nx>& out) {
  requires M::nx >
  0 && M::nu > 0 && M::nw > 0;
  m.template f<double>(x, w, out);
  { m.system() } -> std::convertible_to<const SystemData<M::nx, M::nu, M::nw>&>;
  { M::kName } -> std::convertible_to<const char*>;
};

template <class M>
using SystemOf = SystemData<M::nx, M::nu, M::nw>;

/// A model whose input gain depends on the state, x' = f(x, w) + G(x) u (method section 11),
/// generic in the scalar type like f:
///   template <class T> void inputGain(const Vec<nx,T>& x, Mat<nx,nu,T>& G) const;
/// Its SystemData::G must be zero (checkStateGain, called where a tube or an OCP is built). A
/// model without it has the constant G of its SystemData, the fast special case known at
/// compile time.
template <class M>
concept StateInputGain = InputAffineModel<M> &&
    requires(const M& m, const Vec<M::nx>& x, Mat<M::nx, M::nu>& G) {
  m.template inputGain<double>(x, G);
};

/// Throws InvalidInput when a StateInputGain model's SystemData::G is not zero.
template <InputAffineModel M>
void checkStateGain(const M& m);

/// G(x) of any model: the model's inputGain, or its constant G.
template <InputAffineModel M, class T>
void inputGain(const M& m, const Vec<M::nx, T>& x, Mat<M::nx, M::nu, T>& G) {
  if constexpr (StateInputGain<M>)
    m.template inputGain<T>(x, G);
  else
    G = m.system().G.template cast<T>();
}

/// x' = f(x, w) + G(x) u at any scalar type.
template <InputAffineModel M, class T>
void fieldRhs(const M& m, const Vec<M::nx, T>& x, const Vec<M::nu, T>& u, const Vec<M::nw, T>& w,
              Vec<M::nx, T>& xdot) {
  m.template f<T>(x, w, xdot);
  Mat<M::nx, M::nu, T> G;
  inputGain<M, T>(m, x, G);
  for (int i = 0; i < M::nx; ++i)
    for (int j = 0; j < M::nu; ++j) xdot(i) += G(i, j) * u(j);
}

}  // namespace tubempc

#include "tubempc/model/system_validate.hpp"
