// Fixed-size linear-algebra aliases used throughout tubempc.
#pragma once
#include <Eigen/Core>

namespace tubempc {

/// Column vector of N entries of scalar type T (T = double unless differentiated).
template <int N, class T = double>
using Vec = Eigen::Matrix<T, N, 1>;

/// R x C matrix of scalar type T. Column-major, like all of Eigen.
template <int R, int C, class T = double>
using Mat = Eigen::Matrix<T, R, C>;

/// Matrices with a fixed row count and a run-time column count (e.g. state constraints).
template <int R, class T = double>
using MatX = Eigen::Matrix<T, R, Eigen::Dynamic>;

using VecX = Eigen::VectorXd;
using MatXX = Eigen::MatrixXd;

/// Number of entries of the packed upper triangle of a symmetric n x n matrix.
constexpr int symSize(int n) { return n * (n + 1) / 2; }

}  // namespace tubempc
