// The verdict of a campaign (app/run_verdict.hpp).
#include "tubempc/app/run_verdict.hpp"

#include <sstream>

namespace tubempc::app {

using nlohmann::json;

namespace {

std::int64_t count(const json& c, const char* key) {
  const auto it = c.find(key);
  return it != c.end() && it->is_number() ? it->get<std::int64_t>() : 0;
}

// "t = 1.2 s" for an event's time.
std::string at(const json& first, const std::string& unit) {
  std::ostringstream o;
  o.precision(4);
  o << "t = " << first["t"].get<double>() << (unit.empty() ? "" : " " + unit);
  return o.str();
}

// "in 3 of 50 runs (first at t = 1.2 s, run 7: 'QP failed')" for an event block of the summary.
std::string eventText(const json& e, std::int64_t runs, const std::string& unit) {
  std::ostringstream o;
  o << "in " << e.at("runs").get<std::int64_t>() << " of " << runs << " runs";
  if (e.contains("first")) {
    const json& f = e["first"];
    o << " (first at " << at(f, unit) << ", run " << f["run"].get<int>();
    if (f.contains("cause")) o << ": '" << f["cause"].get<std::string>() << "'";
    o << ")";
  }
  return o.str();
}

bool happened(const json& c, const char* event) {
  return c.contains("events") && c["events"].contains(event) &&
         c["events"][event].value("runs", std::int64_t{0}) > 0;
}

}  // namespace

json runVerdict(const json& c, bool tube, std::int64_t runs, const std::string& unit) {
  std::ostringstream h;
  const json none = json::object();
  const json& ev = c.contains("events") ? c["events"] : none;

  // The earlier of the first failed RTI and the first failed certification.
  json cause = nullptr;
  for (const char* k : {"rti_failure", "certification_failure"}) {
    if (!happened(c, k) || !ev[k].contains("first")) continue;
    const json& f = ev[k]["first"];
    if (cause.is_null() || f["t"].get<double>() < cause["t"].get<double>()) {
      cause = f;
      cause["kind"] = std::string(k) == "rti_failure" ? "RTI" : "certification";
    }
  }
  auto causeText = [&]() {
    return cause["kind"].get<std::string>() + " '" + cause["cause"].get<std::string>() + "' at " +
           at(cause, unit) + " (run " + std::to_string(cause["run"].get<int>()) + ")";
  };

  std::string status;
  const bool expired = tube && happened(c, "expiry"), diverged = happened(c, "divergence");
  if (expired || diverged) {
    status = "collapsed";
    h << "COLLAPSED: ";
    if (expired) h << "tubes expired " << eventText(ev["expiry"], runs, unit);
    if (diverged)
      h << (expired ? ", " : "") << "the state diverged "
        << eventText(ev["divergence"], runs, unit);
    if (!cause.is_null())
      h << "; first cause: " << causeText();
    else if (tube)
      h << "; no RTI or certification failed: the high level published nothing in time ("
        << count(c, "fallbacks") << " fallbacks, " << count(c, "handover_rejects")
        << " hand-over rejects)";
  } else if (tube && (count(c, "violating_runs") > 0 || count(c, "tube_exits") > 0 ||
                      count(c, "input_bound_violations") > 0 ||
                      (c.contains("nominal") && c["nominal"].value("violated", false)))) {
    status = "failed";
    h << "FAILED: " << count(c, "violating_runs") << " of " << runs
      << " runs crossed a state constraint, " << count(c, "tube_exits") << " tube exits, "
      << count(c, "input_bound_violations") << " input-bound violations";
    if (!cause.is_null()) h << "; first failure: " << causeText();
  } else if (!tube && count(c, "violating_runs") > 0) {
    // Not a failure of the program (certainty-equivalent MPC guarantees nothing under a
    // disturbance; the crossings are the comparison's point), but never headlined as "ok".
    status = "crossed";
    h << "crossed a state constraint in " << count(c, "violating_runs") << " of " << runs
      << " runs (no guarantee under disturbance)";
    if (happened(c, "rti_failure"))
      h << "; RTIs failed " << eventText(ev["rti_failure"], runs, unit);
  } else {
    status = tube ? "held" : "ok";
    h << status;
    if (happened(c, "rti_failure"))
      h << "; RTIs failed " << eventText(ev["rti_failure"], runs, unit)
        << (tube ? ", a failed RTI's tube published only where it certified" : "");
  }
  return {{"status", status}, {"headline", h.str()}, {"first_cause", cause}};
}

}  // namespace tubempc::app
