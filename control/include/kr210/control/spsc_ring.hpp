#pragma once
/// A bounded lock-free single-producer single-consumer ring (Lamport queue with cached indices).
///
/// Exactly one thread may push and exactly one (other) thread may pop. Construction allocates the
/// storage (set-up code); try_push / try_pop are wait-free, noexcept and never allocate, so the
/// control thread may use either end. A full ring refuses the push (the caller counts the drop),
/// an empty ring answers "nothing new": nobody ever blocks.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace kr210::control {

template <typename T>
class SpscRing {
  static_assert(std::is_nothrow_copy_assignable_v<T>, "ring elements are copied on the RT path");
  static_assert(std::is_nothrow_default_constructible_v<T>);

 public:
  /// `capacity` must be a power of two >= 2 (throws std::invalid_argument otherwise).
  explicit SpscRing(std::size_t capacity)
      : capacity_(capacity), mask_(capacity - 1), slots_(nullptr) {
    if (capacity < 2 || (capacity & (capacity - 1)) != 0) {
      throw std::invalid_argument("SpscRing capacity must be a power of two >= 2, got " +
                                  std::to_string(capacity));
    }
    slots_ = std::make_unique<T[]>(capacity);
  }
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;
  SpscRing(SpscRing&&) = delete;
  SpscRing& operator=(SpscRing&&) = delete;

  /// Producer thread only. False when the ring is full (the value is not stored).
  [[nodiscard]] bool try_push(const T& value) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ >= capacity_) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ >= capacity_) {
        return false;
      }
    }
    slots_[head & mask_] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  /// Consumer thread only. False when the ring is empty (`out` untouched).
  [[nodiscard]] bool try_pop(T& out) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) {
        return false;
      }
    }
    out = slots_[tail & mask_];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  /// Elements waiting (exact from either end's own thread, approximate from others).
  [[nodiscard]] std::size_t size() const noexcept {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }
  [[nodiscard]] bool empty() const noexcept { return size() == 0; }
  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_; }

 private:
  static constexpr std::size_t kLine = 64;
  const std::size_t capacity_;
  const std::size_t mask_;
  std::unique_ptr<T[]> slots_;
  alignas(kLine) std::atomic<std::size_t> head_{0};  // written by the producer
  std::size_t tail_cache_ = 0;                       // producer's view of tail_
  alignas(kLine) std::atomic<std::size_t> tail_{0};  // written by the consumer
  std::size_t head_cache_ = 0;                       // consumer's view of head_
};

/// The newest value of something one thread publishes and one other thread reads (a triple
/// buffer): the writer never waits and never overwrites what the reader holds; the reader gets
/// the latest complete value or, when nothing new was published, the one it already had.
/// publish() and read() are wait-free, noexcept and allocation free.
template <typename T>
class TripleBuffer {
  // Not static_assert'ed nothrow: Eigen's fixed-size assignment is not marked noexcept, though it
  // neither allocates nor throws.

 public:
  TripleBuffer() = default;
  TripleBuffer(const TripleBuffer&) = delete;
  TripleBuffer& operator=(const TripleBuffer&) = delete;

  /// Writer thread only.
  void publish(const T& value) noexcept {
    slots_[back_] = value;
    const std::uint8_t old =
        middle_.exchange(static_cast<std::uint8_t>(back_ | kDirty), std::memory_order_acq_rel);
    back_ = static_cast<std::uint8_t>(old & kIndex);
  }

  /// Reader thread only (one at a time). True when `out` is newer than the previous read.
  bool read(T& out) noexcept {
    bool fresh = false;
    if ((middle_.load(std::memory_order_relaxed) & kDirty) != 0) {
      const std::uint8_t old = middle_.exchange(front_, std::memory_order_acq_rel);
      front_ = static_cast<std::uint8_t>(old & kIndex);
      fresh = true;
    }
    out = slots_[front_];
    return fresh;
  }

 private:
  static constexpr std::uint8_t kIndex = 3;
  static constexpr std::uint8_t kDirty = 4;
  std::array<T, 3> slots_{};
  std::uint8_t back_ = 0;  // writer's slot
  alignas(64) std::atomic<std::uint8_t> middle_{1};
  alignas(64) std::uint8_t front_ = 2;  // reader's slot
};

}  // namespace kr210::control
