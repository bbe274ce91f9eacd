// Real-time discipline: DenseQpSolver::solve() allocates nothing, in any outcome.
//
// AllocationScope counts operator new. Eigen's own heap buffers go through std::malloc, not
// operator new, so this binary also interposes malloc & co. (glibc's __libc_* entry points)
// and counts those calls too. Skipped under AddressSanitizer, which owns malloc.
#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>
#include <cstdlib>

#include "alloc_counter.hpp"
#include "qp/random_qp.hpp"
#include "tubempc/qp/qp_solver.hpp"

#if defined(__SANITIZE_ADDRESS__) || defined(__has_feature)
#if defined(__SANITIZE_ADDRESS__)
#define TUBEMPC_QP_NO_MALLOC_HOOK 1
#elif __has_feature(address_sanitizer)
#define TUBEMPC_QP_NO_MALLOC_HOOK 1
#endif
#endif

namespace {
std::atomic<std::size_t> g_mallocs{0};
}  // namespace

#if !defined(TUBEMPC_QP_NO_MALLOC_HOOK) && defined(__GLIBC__)
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);

void* malloc(std::size_t n) noexcept {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
void* calloc(std::size_t c, std::size_t n) noexcept {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(c, n);
}
void* realloc(void* p, std::size_t n) noexcept {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t a, std::size_t n) noexcept {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(a, n);
}
int posix_memalign(void** p, std::size_t a, std::size_t n) noexcept {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  *p = __libc_memalign(a, n);
  return *p ? 0 : 12;  // ENOMEM
}
}
constexpr bool kMallocHooked = true;
#else
constexpr bool kMallocHooked = false;
#endif

using namespace tubempc;
using namespace tubempc::qptest;

namespace {

struct Counts {
  std::size_t news, mallocs;
};

template <class F>
Counts count(F&& f) {
  const std::size_t m0 = g_mallocs.load();
  tubempc::testing::AllocationScope scope;
  f();
  return {scope.allocations(), g_mallocs.load() - m0};
}

}  // namespace

TEST(DenseQpAlloc, MallocHookIsActive) {
  if (!kMallocHooked) GTEST_SKIP() << "malloc not interposed (sanitizer build)";
  static void* volatile sink;
  const Counts c = count([] {
    sink = std::malloc(64);
    std::free(sink);
  });
  EXPECT_EQ(c.mallocs, 1u);  // the counter sees malloc calls
  // ... including Eigen's heap buffers, which operator new (AllocationScope) never sees.
  static volatile double total;
  const Counts e = count([] {
    const VecX v = VecX::Ones(100);
    total = v.sum();
  });
  EXPECT_EQ(e.news, 0u);
  EXPECT_EQ(e.mallocs, 1u);
  EXPECT_EQ(total, 100.0);
}

TEST(DenseQpAlloc, SolveDoesNotAllocate) {
  struct Size {
    int nv, nc;
  };
  for (const Size s : {Size{18, 40}, Size{105, 200}, Size{150, 300}}) {
    RandomQpSpec sp;
    sp.nv = s.nv;
    sp.nc = s.nc;
    sp.cond = 1e4;
    sp.eqFraction = 0.05;
    PlantedQp P = randomFeasibleQp(sp, 17 + s.nv);
    PlantedQp bad = P;
    std::mt19937_64 rng(4);
    makeInfeasible(bad.qp, bad.xStar, 0, rng);
    DenseQp nanQp = P.qp;
    nanQp.g(0) = NAN;
    QpOptions tight;
    tight.maxIterations = 1;

    DenseQpSolver solver(s.nv, s.nc), limited(s.nv, s.nc, tight);
    QpSolution sol(s.nv, s.nc);
    QpStatus cold{}, warm{}, infeasible{}, invalid{}, limit{};
    const Counts c = count([&] {
      cold = solver.solve(P.qp, sol);
      warm = solver.solve(P.qp, sol);
      infeasible = solver.solve(bad.qp, sol);
      invalid = solver.solve(nanQp, sol);
      limit = limited.solve(P.qp, sol);
      solver.setWarmStart(sol);
    });
    EXPECT_EQ(cold, QpStatus::Optimal);
    EXPECT_EQ(warm, QpStatus::Optimal);
    EXPECT_EQ(infeasible, QpStatus::Infeasible);
    EXPECT_EQ(invalid, QpStatus::InvalidInput);
    EXPECT_EQ(limit, QpStatus::IterationLimit);
    EXPECT_EQ(c.news, 0u) << s.nv << "x" << s.nc;
    EXPECT_EQ(c.mallocs, 0u) << s.nv << "x" << s.nc;
  }
}
