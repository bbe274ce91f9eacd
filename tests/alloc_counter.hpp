// Counts heap calls made by the current thread, to prove that the real-time paths (mu, the
// plant step, the RTI's prepare()/feedback()/shift(), the controllers' update) allocate and
// free nothing.
//
// Two entry points are counted: operator new/delete (replaced in alloc_counter.cpp) and the C
// allocator (malloc, calloc, realloc, aligned_alloc, posix_memalign, free), which Eigen uses
// for its dynamic matrices. The C functions are wrapped by the linker
// (-Wl,--wrap=malloc,... in tests/CMakeLists.txt), so every call from the test objects and
// from the static library linked into the test is seen, also under AddressSanitizer (the
// wrapper forwards to the sanitizer's malloc). Calls made inside shared libraries (libstdc++,
// Ipopt) are not; their operator new calls are, through the replacement.
// tests/alloc_counter_test.cpp proves in every test binary that the counter sees them.
#pragma once
#include <cstddef>

namespace tubempc::testing {

/// Allocations (operator new, malloc, calloc, realloc, aligned_alloc, posix_memalign) made
/// by this thread since it started.
std::size_t allocationCount();
/// Releases (operator delete, free) made by this thread since it started.
std::size_t freeCount();
/// Bytes requested by those allocations (gross: releases do not subtract).
std::size_t allocatedBytes();

/// RAII: counts the allocations and releases made by this thread while it lives.
class AllocationScope {
 public:
  AllocationScope() : alloc0_(allocationCount()), free0_(freeCount()), bytes0_(allocatedBytes()) {}
  std::size_t allocations() const { return allocationCount() - alloc0_; }
  std::size_t bytes() const { return allocatedBytes() - bytes0_; }
  std::size_t frees() const { return freeCount() - free0_; }
  /// Every heap call: what a real-time path must keep at zero.
  std::size_t heapCalls() const { return allocations() + frees(); }

 private:
  std::size_t alloc0_, free0_, bytes0_;
};

}  // namespace tubempc::testing
