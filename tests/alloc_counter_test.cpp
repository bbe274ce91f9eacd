// Linked into every test binary: the counter behind the "allocates nothing" claims sees
// every kind of heap call the real-time code could make, in this very binary.
#include "alloc_counter.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cstdlib>
#include <vector>

using tubempc::testing::AllocationScope;

namespace {
// Volatile sinks keep the compiler from eliding a malloc/free pair.
void* volatile g_sink = nullptr;
volatile double g_value = 0.0;
std::vector<double>* volatile g_vector = nullptr;
}  // namespace

TEST(AllocationCounter, SeesAnEigenDynamicVector) {
  AllocationScope scope;
  {
    Eigen::VectorXd v(100);  // Eigen's heap buffer: std::malloc, not operator new
    v.setConstant(0.5);
    g_value = v.sum();
  }
  const std::size_t allocs = scope.allocations(), frees = scope.frees();
  EXPECT_EQ(allocs, 1u);
  EXPECT_EQ(frees, 1u);
  EXPECT_EQ(g_value, 50.0);
}

TEST(AllocationCounter, SeesAnEigenTemporary) {
  // The kind of temporary a real-time path must not make: a product with a dynamic result.
  const Eigen::MatrixXd A = Eigen::MatrixXd::Identity(8, 8);
  const Eigen::VectorXd x = Eigen::VectorXd::Ones(8);
  AllocationScope scope;
  g_value = (A * x).sum();
  const std::size_t allocs = scope.allocations(), frees = scope.frees();
  EXPECT_GE(allocs, 1u);
  EXPECT_EQ(allocs, frees);
  EXPECT_EQ(g_value, 8.0);
}

TEST(AllocationCounter, SeesEveryCAllocatorEntryPoint) {
  AllocationScope scope;
  g_sink = std::malloc(64);
  g_sink = std::realloc(g_sink, 128);
  std::free(g_sink);
  g_sink = std::calloc(4, 16);
  std::free(g_sink);
  g_sink = std::aligned_alloc(64, 128);
  std::free(g_sink);
  void* p = nullptr;
  ASSERT_EQ(posix_memalign(&p, 64, 128), 0);
  g_sink = p;
  std::free(g_sink);
  const std::size_t allocs = scope.allocations(), frees = scope.frees();
  EXPECT_EQ(allocs, 5u);  // malloc, realloc, calloc, aligned_alloc, posix_memalign
  EXPECT_EQ(frees, 4u);
}

TEST(AllocationCounter, SeesOperatorNewAndDelete) {
  AllocationScope scope;
  g_vector = new std::vector<double>(16);  // the vector object and its buffer
  delete g_vector;
  const std::size_t allocs = scope.allocations(), frees = scope.frees();
  EXPECT_EQ(allocs, 2u);
  EXPECT_EQ(frees, 2u);
}

TEST(AllocationCounter, QuietCodeCountsNothing) {
  Eigen::VectorXd v = Eigen::VectorXd::Ones(100), w(100);
  AllocationScope scope;
  w.noalias() = 2.0 * v;
  g_value = w.sum();
  const std::size_t calls = scope.heapCalls();
  EXPECT_EQ(calls, 0u);
  EXPECT_EQ(g_value, 200.0);
}
