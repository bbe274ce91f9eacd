// `tubempc run` writes the tube it flies: re-read the CSVs with a parser of our own and check,
// at every row, that the recorded diag(Q) is a diagonal (positive) and that the state lies
// in the box the ellipsoid (x - q)^T Q^-1 (x - q) <= 1 implies, |x_i - q_i| <= sqrt(Q_ii).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.hpp"

namespace {

namespace fs = std::filesystem;

struct Csv {
  std::map<std::string, std::size_t> col;  // column name -> index
  std::vector<std::vector<std::string>> rows;
};

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  return out;
}

Csv readCsv(const fs::path& p) {
  Csv c;
  std::ifstream f(p);
  std::string line;
  if (!std::getline(f, line)) return c;
  const auto names = split(line);
  for (std::size_t i = 0; i < names.size(); ++i) c.col[names[i]] = i;
  while (std::getline(f, line)) {
    c.rows.push_back(split(line));
    EXPECT_EQ(c.rows.back().size(), names.size()) << p << " row " << c.rows.size();
  }
  return c;
}

// Column index of the name c followed by i (x3, q3, Q3).
std::size_t column(const Csv& csv, char c, int i) {
  std::string name(1, c);
  name += std::to_string(i);
  return csv.col.at(name);
}

// Every row: Q_ii > 0 and, with x the state, |x_i - q_i| <= sqrt(Q_ii) (1 + tol). Counts
// the failing rows (reporting the first) and returns the largest |x_i - q_i| / sqrt(Q_ii).
double checkRows(const Csv& c, const char* name, bool withState, double tol) {
  double worst = 0.0;
  int bad = 0;
  std::string first;
  for (std::size_t r = 0; r < c.rows.size(); ++r) {
    for (int i = 1; i <= 10; ++i) {
      const double Qii = std::stod(c.rows[r].at(column(c, 'Q', i)));
      double e = 0.0;
      if (withState)
        e = std::abs(std::stod(c.rows[r].at(column(c, 'x', i))) -
                     std::stod(c.rows[r].at(column(c, 'q', i))));
      const bool ok = Qii > 0.0 && e <= std::sqrt(Qii) * (1.0 + tol);
      if (ok) {
        worst = std::max(worst, e / std::sqrt(Qii));
      } else if (bad++ == 0) {
        first = "row " + std::to_string(r + 1) + " (t " + c.rows[r][1] +
                "), i = " + std::to_string(i) + ": Q_ii " + std::to_string(Qii) + ", |x_i - q_i| " +
                std::to_string(e);
      }
    }
  }
  EXPECT_EQ(bad, 0) << name << ": first " << first;
  return worst;
}

}  // namespace

TEST(RunCsv, RecordedTubesHaveAPositiveDiagonalThatBoundsTheState) {
  const fs::path dir = fs::path(::testing::TempDir()) / "tubempc_run_csv";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "tiny.toml") << "scenario = \"tiny\"\n[sim]\nduration = 1.0\n"
                                      "fine_period = 1e-4\nruns = 2\n[tube]\neps = 1e-4\n";
  const auto r =
      tubempc::testing::runApp("run " + (dir / "tiny.toml").string() + " --out " +
                               (dir / "out").string() + " --controller tube -q --no-figures");
  ASSERT_EQ(r.status, 0) << r.out;  // the tube controller kept its guarantees
  std::ifstream sf(dir / "out" / "summary.json");
  const auto s = nlohmann::json::parse(sf);
  ASSERT_EQ(s.at("tube").at("tube_exits"), 0);
  // The exit check allows (x-q)^T Q^-1 (x-q) <= 1 + exit_tol; the CSVs print 10 digits.
  const double tol = std::sqrt(1.0 + s.at("tube").at("exit_tol").get<double>()) - 1.0 + 1e-6;

  const Csv traj = readCsv(dir / "out" / "trajectories_tube.csv");
  // The nominal run and the two disturbed runs, every 10 ms over 1 s.
  ASSERT_GE(traj.rows.size(), 3u * 100u);
  const double worst = checkRows(traj, "trajectories_tube.csv", true, tol);
  // The disturbance moves the state inside the tube, not only at its centre.
  EXPECT_GT(worst, 0.0);
  RecordProperty("worstStateToRadius", std::to_string(worst));

  const Csv tubes = readCsv(dir / "out" / "tubes.csv");
  ASSERT_FALSE(tubes.rows.empty());
  checkRows(tubes, "tubes.csv", false, tol);
  // The initial tube starts at the configured Q(0) = eps I.
  ASSERT_EQ(tubes.rows[0][0], "initial");
  for (int i = 1; i <= 10; ++i)
    EXPECT_NEAR(std::stod(tubes.rows[0].at(column(tubes, 'Q', i))), 1e-4, 1e-12) << i;
  fs::remove_all(dir);
}
