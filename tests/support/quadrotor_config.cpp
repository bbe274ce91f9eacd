// The quadrotor's parameters and its controllers' settings with the Lemma 1 bounder.
#include "support/quadrotor_config.hpp"

#include "quadrotor/bounder.hpp"
#include "support/quadrotor_instances.hpp"  // the shared instances
#include "tubempc/scenario/model_registry.hpp"

namespace tubempc {

namespace {
QuadrotorBounder lemma1(const ScenarioConfig& c, const Quadrotor& m) {
  return QuadrotorBounder(
      m, QuadrotorBounder::parseForm(c.tube.bounder == "auto" ? "trace" : c.tube.bounder));
}
}  // namespace

QuadrotorParams quadrotorParams(const ModelConfig& c) {
  if (c.name != "quadrotor")
    throw InvalidInput("model.name: '" + c.name + "' is not the quadrotor");
  return modelParams<QuadrotorParams>(c);
}

TubeOcpSettings tubeSettings(const ScenarioConfig& c, const Quadrotor& m) {
  return tubeSettings(c, m, lemma1(c, m));
}

InvariantSet<10, 3> invariantSet(const ScenarioConfig& c, const Quadrotor& m, int grid) {
  return invariantSet(c, m, lemma1(c, m), grid);
}

}  // namespace tubempc
