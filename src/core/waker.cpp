#include "core/waker.hpp"

#include <stdexcept>

#if defined(__linux__)
#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <cerrno>
#endif

namespace mh::core {

#if defined(__linux__)

Waker::Waker() : fd_(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) {
  if (fd_ < 0) throw std::runtime_error("eventfd failed");
}

Waker::~Waker() { ::close(fd_); }

void Waker::notify() {
  // acq_rel: releases the caller's writes (e.g. a ring commit) to the consumer's
  // exchange in wait_for, which acquires them.
  if (state_.exchange(kPending, std::memory_order_acq_rel) != kSleeping) return;
  const std::uint64_t one = 1;
  [[maybe_unused]] auto n = ::write(fd_, &one, sizeof one);
}

bool Waker::begin_sleep() {
  // Notified while awake: consume it without a syscall. Producers only ever store
  // kPending, so this loop ends within a few tries.
  std::uint32_t s = state_.load(std::memory_order_acquire);
  for (;;) {
    if (s == kPending) {
      if (state_.compare_exchange_weak(s, kAwake, std::memory_order_acq_rel, std::memory_order_acquire)) return false;
    } else if (state_.compare_exchange_weak(s, kSleeping, std::memory_order_acq_rel, std::memory_order_acquire)) {
      return true;
    }
  }
}

bool Waker::end_sleep(bool fd_readable) {
  if (fd_readable) {
    std::uint64_t v = 0;
    [[maybe_unused]] auto n = ::read(fd_, &v, sizeof v);
  }
  // kPending: some notify() came since we announced sleeping (it wrote the eventfd, which
  // we drained above, or it is about to; a late write only costs one spurious wake-up).
  return state_.exchange(kAwake, std::memory_order_acq_rel) == kPending;
}

bool Waker::wait_for(std::chrono::nanoseconds timeout) {
  if (!begin_sleep()) return true;
  pollfd p{fd_, POLLIN, 0};
  const auto ms = std::chrono::ceil<std::chrono::milliseconds>(timeout).count();
  const int r = ::poll(&p, 1, static_cast<int>(ms < 0 ? 0 : ms));
  return end_sleep(r > 0);
}

#else

Waker::Waker() = default;
Waker::~Waker() = default;

void Waker::notify() {
  {
    std::lock_guard lock(mutex_);
    pending_ = true;
  }
  cv_.notify_one();
}

bool Waker::wait_for(std::chrono::nanoseconds timeout) {
  std::unique_lock lock(mutex_);
  const bool woke = cv_.wait_for(lock, timeout, [this] { return pending_; });
  pending_ = false;
  return woke;
}

#endif

}  // namespace mh::core
