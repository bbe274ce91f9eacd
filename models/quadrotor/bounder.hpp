// Nonlinearity bounders for the quadrotor (method section 6, Lemma 1). Only f4 and f5 are
// nonlinear: n_i = g (tan(xi_j) - tan(q_j) - (xi_j - q_j) / cos^2 q_j), (i, j) = (4, 7),
// (5, 8), and for |xi_j - q_j| <= D_j = sqrt(Q_jj), |q_j| + D_j < pi/2,
//   |n_i| <= om(q_j, D_j) = g / cos^2 q_j (tan D - D + D tan|q| tan D) / (1 - tan|q| tan D).
// Omega = diag(a) with a_4, a_5 from one of three forms:
//   Volume:  a_i = m om_i^2          (m = 2; the smallest-volume ellipse around the box)
//   Trace:   a_i = om_i (om_4 + om_5) (the smallest-trace ellipse around the box)
//   Printed: a_i = om_i^2            (the paper's print; NOT a bounder, Fix of method
//                                     section 6: the ellipse is inscribed in the box, kept
//                                     as a variant)
// Both rigorous forms satisfy sum_i om_i^2 / a_i = 1, i.e. contain the box.
#pragma once
#include <array>
#include <cmath>
#include <string_view>
#include <utility>

#include "quadrotor/quadrotor.hpp"
#include "tubempc/core/error.hpp"

namespace tubempc {

class QuadrotorBounder {
 public:
  enum class Form { Volume, Trace, Printed };
  static constexpr double kTinyVariance = 1e-30;  ///< keeps d sqrt(Q_jj) finite at 0
  /// Omega's dependence on (q, Q) is the same wherever it is valid (the branches change values
  /// only): the tube Jacobian traces it once (tube/tube_jacobian.hpp).
  static constexpr bool kFixedDependence = true;

  explicit QuadrotorBounder(const Quadrotor& m, Form form = Form::Trace)
      : g_(m.params().g), form_(form) {}

  Form form() const { return form_; }

  /// The tube OCP keeps |q_j| + sqrt(Q_jj) <= domainLimit for j = 7, 8 (method 8.4: 1.3,
  /// safely inside Lemma 1's pi/2).
  std::array<std::pair<int, double>, 2> domainLimits() const {
    return {{{6, domainLimit_}, {7, domainLimit_}}};
  }
  void setDomainLimit(double v) { domainLimit_ = v; }
  const char* name() const { return formName(form_); }
  static const char* formName(Form f) {
    switch (f) {
      case Form::Volume:
        return "volume";
      case Form::Trace:
        return "trace";
      case Form::Printed:
        return "printed";
    }
    return "?";
  }
  /// Parses "volume", "trace" or "printed"; throws InvalidInput otherwise.
  static Form parseForm(std::string_view s) {
    for (Form f : {Form::Volume, Form::Trace, Form::Printed})
      if (s == formName(f)) return f;
    throw InvalidInput("unknown bounder '" + std::string(s) +
                       "' (expected volume, trace or printed)");
  }

  /// The Lemma 1 bound on |n| for centre angle qj and half-width D.
  template <class T>
  T om(const T& qj, const T& D) const {
    using std::abs, std::cos, std::tan;
    const T tq = tan(abs(qj)), tD = tan(D), c = cos(qj);
    return g_ / (c * c) * (tD - D + D * tq * tD) / (1.0 - tq * tD);
  }

  template <class T>
  bool omega(const Vec<10, T>& q, const Mat<10, 10, T>& Q, Mat<10, 10, T>& Omega) const {
    using std::abs, std::sqrt;
    Omega.setZero();
    T o[2];
    for (int k = 0; k < 2; ++k) {
      const int j = 6 + k;  // x7, x8 (0-based 6, 7)
      const T D = sqrt(Q(j, j) + kTinyVariance);
      if (!(abs(q(j)) + D < M_PI / 2)) return false;
      o[k] = om(q(j), D);
    }
    for (int k = 0; k < 2; ++k) {
      const int i = 3 + k;  // x4, x5
      switch (form_) {
        case Form::Volume:
          Omega(i, i) = 2.0 * o[k] * o[k];
          break;
        case Form::Trace:
          Omega(i, i) = o[k] * (o[0] + o[1]);
          break;
        case Form::Printed:
          Omega(i, i) = o[k] * o[k];
          break;
      }
    }
    return true;
  }

 private:
  double g_;
  Form form_;
  double domainLimit_ = 1.3;
};

}  // namespace tubempc
