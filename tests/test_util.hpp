// Shared helpers for the tests: finite differences, random SPD matrices, files, the program.
// the program.
#pragma once
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <Eigen/Core>
#include <Eigen/QR>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "tubempc/core/types.hpp"
#include "tubempc/scenario/model_registry.hpp"

namespace tubempc::testing {

/// Central finite-difference Jacobian of y = F(x) (F: VectorXd -> VectorXd).
template <class F>
Eigen::MatrixXd fdJacobian(const F& fun, const Eigen::VectorXd& x, double h = 1e-6) {
  const Eigen::VectorXd y0 = fun(x);
  Eigen::MatrixXd J(y0.size(), x.size());
  for (Eigen::Index j = 0; j < x.size(); ++j) {
    Eigen::VectorXd xp = x, xm = x;
    const double hj = h * std::max(1.0, std::abs(x(j)));
    xp(j) += hj;
    xm(j) -= hj;
    J.col(j) = (fun(xp) - fun(xm)) / (2 * hj);
  }
  return J;
}

/// Random symmetric positive definite matrix with eigenvalues in [lmin, lmax] and a
/// random orientation (so that it is strongly correlated, not diagonal).
template <int N>
Mat<N, N> randomSpd(std::mt19937_64& rng, double lmin, double lmax) {
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> u(std::log(lmin), std::log(lmax));
  Mat<N, N> X;
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) X(i, j) = g(rng);
  Eigen::HouseholderQR<Mat<N, N>> qr(X);
  const Mat<N, N> V = qr.householderQ();
  Vec<N> ev;
  for (int i = 0; i < N; ++i) ev(i) = std::exp(u(rng));
  const Mat<N, N> S = V * ev.asDiagonal() * V.transpose();
  return 0.5 * (S + S.transpose());  // exactly symmetric
}

/// The whole file as text; a test failure (and "") when it cannot be read.
inline std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    ADD_FAILURE() << "cannot read " << path;
    return {};
  }
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Runs the tubempc program with args (stderr merged into stdout).
struct AppRun {
  int status;
  std::string out;
};
inline AppRun runApp(const std::string& args) {
  const std::string cmd = std::string(TUBEMPC_APP_PATH) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  while (std::size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  const int st = pclose(p);
  return {WEXITSTATUS(st), out};
}

/// The registered models with a scenario file models/<name>/scenario.toml: every one but the
/// quadrotor (examples/quadrotor.toml). The "every model" tests loop over these, so a new
/// model's folder is covered without editing a test (docs/tutorial.md).
inline std::vector<std::string> modelsWithScenarioFiles() {
  std::vector<std::string> out;
  for (const ModelEntry* e : registeredModels()) {
    const std::string name(e->name);
    if (std::filesystem::exists(std::string(TUBEMPC_SOURCE_DIR) + "/models/" + name +
                                "/scenario.toml"))
      out.push_back(name);
  }
  return out;
}

}  // namespace tubempc::testing
