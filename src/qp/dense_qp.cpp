#include "tubempc/qp/dense_qp.hpp"

namespace tubempc {

const char* to_string(QpStatus s) {
  switch (s) {
    case QpStatus::Optimal:
      return "Optimal";
    case QpStatus::Infeasible:
      return "Infeasible";
    case QpStatus::IterationLimit:
      return "IterationLimit";
    case QpStatus::InvalidInput:
      return "InvalidInput";
    case QpStatus::NumericalError:
      return "NumericalError";
  }
  return "Unknown";
}

}  // namespace tubempc
