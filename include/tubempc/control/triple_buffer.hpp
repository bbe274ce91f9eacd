// A lock-free single-producer single-consumer triple buffer: the high level (producer) fills
// back() and publishes it; the low level (consumer) picks up the newest published buffer with
// update() and reads front(). Neither side ever waits for the other, and handing a buffer over
// copies nothing (only an index changes hands), so T may be large (a whole published tube).
//
// Three slots: the producer owns one (back), the consumer owns one (front), and the third
// ("middle") is in flight, its index held in one atomic byte together with a fresh flag.
//   publish(): exchange(back | fresh) -> the producer now owns the old middle.
//   update():  if fresh, exchange(front) -> the consumer now owns the newest published slot.
// Memory ordering: both exchanges are acq_rel. The release half of publish() makes the
// producer's writes into the slot visible to the consumer whose exchange (acquire) takes that
// slot; the release half of update() orders the consumer's last reads of its old front before
// the producer's next publish() (acquire) hands that slot back to the producer for writing.
// Every slot therefore has one owner at a time and no access to T is a data race.
//
// The slot the producer gets back from publish() holds older data (whatever the consumer last
// read, or the prototype): the producer must rewrite all of it before the next publish().
#pragma once
#include <array>
#include <atomic>
#include <cstdint>

namespace tubempc {

template <class T>
class TripleBuffer {
 public:
  /// The three slots are copies of the prototype (all allocation happens here); front() is
  /// the prototype until the first publish() reaches the consumer.
  explicit TripleBuffer(const T& prototype) : slots_{prototype, prototype, prototype} {}
  TripleBuffer(const TripleBuffer&) = delete;
  TripleBuffer& operator=(const TripleBuffer&) = delete;

  // --- producer side (one thread) ---
  /// The slot to write the next value into.
  T& back() { return slots_[back_]; }
  /// Hands back() to the consumer; back() then refers to another slot (with stale data).
  void publish() {
    const std::uint8_t prev = middle_.exchange(back_ | kFresh, std::memory_order_acq_rel);
    back_ = prev & kIndex;
  }

  // --- consumer side (one thread) ---
  /// Switches front() to the newest published value. True when it switched (a value was
  /// published since the last switch), false when front() is still the newest.
  bool update() {
    // Relaxed is enough for the test: only the producer sets the flag and only this thread
    // clears it, so a set flag stays set until the exchange below, which synchronises.
    if (!(middle_.load(std::memory_order_relaxed) & kFresh)) return false;
    const std::uint8_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = prev & kIndex;
    return true;
  }
  const T& front() const { return slots_[front_]; }
  T& front() { return slots_[front_]; }

 private:
  static constexpr std::uint8_t kIndex = 0x3, kFresh = 0x4;
  static_assert(std::atomic<std::uint8_t>::is_always_lock_free);

  std::array<T, 3> slots_;
  // Each side's index on its own cache line, so the fast loop's reads of front_ do not
  // bounce with the producer's writes of back_.
  alignas(64) std::uint8_t back_ = 0;
  alignas(64) std::uint8_t front_ = 1;
  alignas(64) std::atomic<std::uint8_t> middle_{2};
};

}  // namespace tubempc
