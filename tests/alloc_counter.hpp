// Counts heap allocations made by the current thread, to prove that the real-time
// paths (mu, the plant step, later prepare()/feedback()) allocate nothing.
#pragma once
#include <cstddef>

namespace tubempc::testing {

/// Number of operator new calls made by this thread since the program started.
std::size_t allocationCount();

/// RAII: counts the allocations made by this thread while it lives.
class AllocationScope {
 public:
  AllocationScope() : start_(allocationCount()) {}
  std::size_t allocations() const { return allocationCount() - start_; }

 private:
  std::size_t start_;
};

}  // namespace tubempc::testing
