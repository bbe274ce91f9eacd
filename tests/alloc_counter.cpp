#include "alloc_counter.hpp"

#include <cstdlib>
#include <new>

// The linker redirects every malloc/calloc/realloc/free/aligned_alloc/posix_memalign call of
// the test executable's objects and static libraries to __wrap_X; __real_X is the real one
// (glibc's, or AddressSanitizer's in the sanitizer build). A missing --wrap option makes the
// link fail on __real_X instead of silently counting nothing.
extern "C" {
void* __real_malloc(std::size_t);
void* __real_calloc(std::size_t, std::size_t);
void* __real_realloc(void*, std::size_t);
void* __real_aligned_alloc(std::size_t, std::size_t);
int __real_posix_memalign(void**, std::size_t, std::size_t);
void __real_free(void*);
}

namespace {
// Plain integers in static TLS: reading them never allocates (no TLS constructor).
thread_local std::size_t g_allocations = 0;
thread_local std::size_t g_frees = 0;
thread_local std::size_t g_bytes = 0;
}  // namespace

std::size_t tubempc::testing::allocationCount() { return g_allocations; }
std::size_t tubempc::testing::freeCount() { return g_frees; }
std::size_t tubempc::testing::allocatedBytes() { return g_bytes; }

extern "C" {
void* __wrap_malloc(std::size_t n) {
  ++g_allocations;
  g_bytes += n;
  return __real_malloc(n);
}
void* __wrap_calloc(std::size_t c, std::size_t n) {
  ++g_allocations;
  g_bytes += c * n;
  return __real_calloc(c, n);
}
void* __wrap_realloc(void* p, std::size_t n) {
  ++g_allocations;
  g_bytes += n;
  return __real_realloc(p, n);
}
void* __wrap_aligned_alloc(std::size_t a, std::size_t n) {
  ++g_allocations;
  g_bytes += n;
  return __real_aligned_alloc(a, n);
}
int __wrap_posix_memalign(void** p, std::size_t a, std::size_t n) {
  ++g_allocations;
  g_bytes += n;
  return __real_posix_memalign(p, a, n);
}
void __wrap_free(void* p) {
  if (p) ++g_frees;
  __real_free(p);
}
}

// operator new/delete: libstdc++'s own versions call malloc from inside the shared library,
// where the linker's wrapping does not reach, so they are replaced here. They go through the
// wrapped malloc/free, which does the counting.
namespace {
void* counted(std::size_t n) {
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* countedAligned(std::size_t n, std::align_val_t a) {
  const std::size_t al = static_cast<std::size_t>(a);
  void* p = nullptr;
  if (posix_memalign(&p, al < sizeof(void*) ? sizeof(void*) : al, n == 0 ? 1 : n) == 0) return p;
  throw std::bad_alloc();
}
}  // namespace

void* operator new(std::size_t n) { return counted(n); }
void* operator new[](std::size_t n) { return counted(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  return std::malloc(n == 0 ? 1 : n);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return std::malloc(n == 0 ? 1 : n);
}
void* operator new(std::size_t n, std::align_val_t a) { return countedAligned(n, a); }
void* operator new[](std::size_t n, std::align_val_t a) { return countedAligned(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
