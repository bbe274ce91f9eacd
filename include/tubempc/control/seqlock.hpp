// A sequence lock for one writer that must never block (the fast loop publishing the measured
// state) and readers that may retry (the MPC thread reading the newest state).
//
// The value is stored as words of std::atomic<uint64_t>, not as a plain T: a reader may read
// while the writer writes, and with plain memory that overlap is a data race (undefined
// behaviour, and reported by ThreadSanitizer) even though the sequence check discards the torn
// copy. Per-word release stores and acquire loads compile to plain moves on x86-64.
// Memory ordering (Boehm, "Can seqlocks get along with programming language memory models?"):
//   writer: seq = s + 1 (relaxed); words (release); seq = s + 2 (release)
//   reader: s1 = seq (acquire); words (acquire); s2 = seq (relaxed); accept if s1 == s2, even
// If the reader saw any word of a write in progress, that word's release store carries the
// odd seq = s + 1 with it, so the acquire load of the word makes s2 >= s + 1 != s1 and the
// copy is retried; if s1 is the even value of a finished write, its acquire load makes every
// word of that write visible.
#pragma once
#include <array>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace tubempc {

template <class T>
class SeqLock {
  static_assert(std::is_trivially_copyable_v<T>, "SeqLock<T> copies T bytewise");

 public:
  SeqLock() : SeqLock(T{}) {}
  explicit SeqLock(const T& initial) { store(initial); }
  SeqLock(const SeqLock&) = delete;
  SeqLock& operator=(const SeqLock&) = delete;

  /// Writer (one thread only): never blocks, never allocates.
  void store(const T& v) {
    std::array<std::uint64_t, kWords> w{};
    std::memcpy(w.data(), &v, sizeof(T));
    const std::uint64_t s = seq_.load(std::memory_order_relaxed);
    seq_.store(s + 1, std::memory_order_relaxed);
    for (std::size_t i = 0; i < kWords; ++i) data_[i].store(w[i], std::memory_order_release);
    seq_.store(s + 2, std::memory_order_release);
  }

  /// Reader (any number of threads): retries while a write overlaps; returns a consistent
  /// copy of the last completed store().
  T load() const {
    std::array<std::uint64_t, kWords> w;
    for (;;) {
      const std::uint64_t s1 = seq_.load(std::memory_order_acquire);
      if (s1 & 1) continue;  // a write is in progress
      for (std::size_t i = 0; i < kWords; ++i) w[i] = data_[i].load(std::memory_order_acquire);
      if (seq_.load(std::memory_order_relaxed) == s1) break;
    }
    T v;
    std::memcpy(&v, w.data(), sizeof(T));
    return v;
  }

  /// Number of completed writes (for tests and diagnostics).
  std::uint64_t version() const { return seq_.load(std::memory_order_acquire) / 2; }

 private:
  static constexpr std::size_t kWords = (sizeof(T) + 7) / 8;
  static_assert(std::atomic<std::uint64_t>::is_always_lock_free);

  alignas(64) std::atomic<std::uint64_t> seq_{0};
  std::array<std::atomic<std::uint64_t>, kWords> data_{};
};

}  // namespace tubempc
