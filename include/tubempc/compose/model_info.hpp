// ModelInfo (scenario/model_registry.hpp) of a constructed model: its system data with the names,
// units and plot states its entry gives.
#pragma once
#include <utility>

#include "tubempc/core/error.hpp"
#include "tubempc/model/system.hpp"
#include "tubempc/scenario/model_registry.hpp"

namespace tubempc {

template <InputAffineModel M>
ModelInfo makeModelInfo(const M& m, std::vector<Quantity> states, std::vector<Quantity> inputs,
                        std::string timeUnit, std::array<int, 2> plotStates) {
  if (states.size() != M::nx || inputs.size() != M::nu)
    throw std::logic_error(std::string(M::kName) + ": one name per state and per input");
  ModelInfo info;
  info.timeUnit = std::move(timeUnit);
  info.states = std::move(states);
  info.inputs = std::move(inputs);
  info.C = m.system().X.C;
  info.c = m.system().X.c;
  info.uLo = m.system().U.lo;
  info.uHi = m.system().U.hi;
  info.qw = m.system().W.q;
  info.Qw = m.system().W.Q;
  info.plotStates = plotStates;
  return info;
}

}  // namespace tubempc
