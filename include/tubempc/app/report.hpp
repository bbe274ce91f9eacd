// The markdown report of `tubempc run`: scenario and model, outcome of both controllers, the
// Table II timing side by side with the paper and ACADO, and links to the figures.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

namespace tubempc::app {

/// Writes dir/report.md from the run's summary (the shape of summary.json: "scenario",
/// "model", "runs", "seed", "duration", "settings", "ce", "tube", "figures", "figures_note").
/// The state and constraint names, units and the time unit come from "model" alone; a summary
/// without it (an older run) still gets a report. A controller whose key is missing gets no
/// column; any other missing or non-numeric value is printed as "-". Throws InvalidInput when
/// the file cannot be written.
void writeReport(const nlohmann::json& summary, const std::string& dir);

}  // namespace tubempc::app
