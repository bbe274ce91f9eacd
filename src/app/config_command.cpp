// `tubempc config [CONFIG]`: the scenario with every key resolved, as the TOML `tubempc run`
// writes to config.toml, without running anything (docs/config.md).
#include "tubempc/app/commands.hpp"
#include "tubempc/compose/load_scenario.hpp"

namespace tubempc::app {

int runConfig(const ConfigArgs& a, std::ostream& out) {
  const ScenarioConfig cfg = a.config.empty() ? defaultScenario() : loadScenario(a.config);
  out << toToml(cfg);
  return 0;
}

}  // namespace tubempc::app
