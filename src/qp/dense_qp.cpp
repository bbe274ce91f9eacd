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

const char* to_string(QpPrepareStatus s) {
  switch (s) {
    case QpPrepareStatus::Ready:
      return "Ready";
    case QpPrepareStatus::InvalidInput:
      return "InvalidInput";
  }
  return "Unknown";
}

}  // namespace tubempc
