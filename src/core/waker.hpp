// Wakes one sleeping consumer thread from any number of producers, without a shared lock.
//
// Thread-safety: notify() from any thread; wait_for() from the single consumer.
// On Linux this is an eventfd behind a three-state word (awake / pending / sleeping): a
// notify() while the consumer is awake only marks the word (one atomic exchange, no
// syscall), and the consumer's next wait_for() returns at once without sleeping. Only a
// notify() that finds the consumer sleeping writes the eventfd. Elsewhere an atomic flag
// plus condition variable.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>

#if !defined(__linux__)
#include <condition_variable>
#include <mutex>
#endif

namespace mh::core {

class Waker {
 public:
  Waker();
  ~Waker();
  Waker(const Waker&) = delete;
  Waker& operator=(const Waker&) = delete;

  // Everything the caller wrote before notify() is visible to the consumer once its
  // wait_for() returns (or its next one does, if it was awake).
  void notify();
  // Sleeps until notified or the timeout passes. Returns true if notified (a notify()
  // since the previous wait_for() returned counts, even if it came while awake).
  bool wait_for(std::chrono::nanoseconds timeout);

#if defined(__linux__)
  // For a consumer that sleeps in its own epoll set (core::EventLoop) instead of
  // wait_for(): fd() becomes readable on a notify() that finds the consumer asleep.
  // begin_sleep() announces the sleep; false means a notify() is already pending (it is
  // consumed: do not sleep). end_sleep() after the wait, `fd_readable` if epoll reported
  // fd(); returns true if notified since begin_sleep().
  int fd() const { return fd_; }
  bool begin_sleep();
  bool end_sleep(bool fd_readable);
#endif

 private:
#if defined(__linux__)
  enum State : std::uint32_t { kAwake = 0, kPending = 1, kSleeping = 2 };
  int fd_ = -1;
  // One word, so a notify() and the consumer's going to sleep are totally ordered: a
  // notify() either sees kSleeping (and writes the eventfd) or leaves kPending, which
  // the consumer sees before it sleeps. No wake-up is lost either way.
  std::atomic<std::uint32_t> state_{kAwake};
#else
  std::mutex mutex_;
  std::condition_variable cv_;
  bool pending_ = false;
#endif
};

}  // namespace mh::core
