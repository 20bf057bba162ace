// One readiness loop (epoll) that serves many sources' descriptors from one thread.
//
// Why: with a thread per UDP tracker, every datagram burst woke each tracker's thread and
// then the hub thread. The hub thread runs this loop instead (see hub.hpp): a burst wakes
// it once, the sources drain and decode their sockets in place, and the hub processes and
// sends what they published in the same pass. A source is attached from its own thread
// (the tracker thread, which then parks) and detached from it when it stops.
//
// Thread-safety: attach(), detach() and notify() from any thread; run_once() and close()
// from the one loop thread; a Source's callbacks run on the loop thread only, between
// attach() and the return of detach(). Linux (epoll). The loop allocates only in
// attach/detach (bookkeeping), never per pass.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <condition_variable>
#include <span>
#include <thread>
#include <vector>

#include "core/waker.hpp"

namespace mh::core {

inline constexpr std::int64_t kNoDeadline = INT64_MAX;

class EventLoop {
 public:
  // What the loop serves: some descriptors and, optionally, a timer.
  class Source {
   public:
    virtual ~Source() = default;
    // `fd` (one of the source's) is readable or has an error pending: take what is queued.
    // Level-triggered: what is left is reported again on the next pass.
    virtual void on_readable(int fd, std::int64_t now_ns) = 0;
    // deadline() has passed.
    virtual void on_deadline(std::int64_t now_ns) = 0;
    // When on_deadline() is due next (steady ns, kNoDeadline = never). The loop reads it
    // after attaching and after every callback into the source.
    virtual std::int64_t deadline() const = 0;
  };

  // The loop sleeps on `waker` too: waker.notify() ends a run_once() wait.
  explicit EventLoop(Waker& waker);
  ~EventLoop();
  EventLoop(const EventLoop&) = delete;
  EventLoop& operator=(const EventLoop&) = delete;

  // Starts serving `source` on `fds`. Returns 0, or the errno of a descriptor epoll
  // refused (a closed socket: EBADF) or ESHUTDOWN after close(); nothing is attached then.
  int attach(Source& source, std::span<const int> fds);
  // Stops serving `source`: once it returns, the loop never calls it again. Waits for the
  // loop thread to acknowledge (one pass) unless called on it or the loop is closed.
  // Unknown sources are ignored.
  void detach(Source& source);
  // Loop thread, from a callback of `source`: stop (or resume) reporting `fd` readable,
  // e.g. for a moment after a socket error, so a persistent error cannot spin the loop.
  void watch(Source& source, int fd, bool on);

  // Loop thread. One pass: due deadlines, then a wait until a descriptor is readable, the
  // earliest source deadline, `until_ns` or a notify, then the readable sources. After
  // every callback into a source, `after_dispatch` (if set) runs: the hub drains what the
  // source published. Returns true if the waker was notified.
  bool run_once(std::int64_t until_ns);
  void set_after_dispatch(std::function<void()> f) { after_dispatch_ = std::move(f); }
  // Makes the calling thread the loop thread before its first run_once(), so a detach()
  // from it acts at once (run_once() does the same).
  void claim_thread() { loop_thread_.store(std::this_thread::get_id(), std::memory_order_relaxed); }
  // Loop thread: the loop stops serving; pending and later attach() calls fail with
  // ESHUTDOWN, detach() returns at once.
  void close();

  // Loop thread, inside after_dispatch: how many descriptors this pass found readable and
  // how many of them have been dispatched (1-based); 1 and 1 after a deadline. Lets the
  // caller batch work (sends) over a pass in which many sources were readable at once.
  std::size_t ready_in_pass() const { return ready_in_pass_; }
  std::size_t dispatched_in_pass() const { return dispatched_in_pass_; }

  std::size_t sources() const { return source_count_.load(std::memory_order_relaxed); }
  // Passes that waited in epoll and passes whose wait ended on readiness (wake-ups).
  std::uint64_t wakeups() const { return wakeups_.load(std::memory_order_relaxed); }

 private:
  struct Entry;
  struct Registration {
    Entry* entry;
    int fd;
    bool live = true;     // false once detached: a stale event of this pass is skipped
    bool watched = true;  // in the epoll set (watch())
  };
  struct Entry {
    Source* source;
    bool dead = false;  // its attach failed: freed by the loop without serving it
    std::int64_t deadline = kNoDeadline;
    std::vector<std::unique_ptr<Registration>> regs;
  };
  void apply_pending();  // loop thread: takes attaches/detaches queued by other threads
  void remove(Source& source);  // loop thread (or any thread once closed), mutex_ held
  void after_call(Entry& e);

  Waker& waker_;
  int epoll_fd_ = -1;
  // Loop thread only (under mutex_ once closed). Removed entries wait in graveyard_ until
  // the pass ends, since that pass's events may still point at their registrations.
  std::vector<std::unique_ptr<Entry>> entries_, graveyard_;
  std::function<void()> after_dispatch_;
  std::size_t ready_in_pass_ = 1, dispatched_in_pass_ = 1;

  std::mutex mutex_;  // guards the pending lists and closed_
  std::condition_variable acked_;
  std::vector<std::unique_ptr<Entry>> pending_attach_;
  std::vector<Source*> pending_detach_;
  std::uint64_t detach_generation_ = 0;  // bumped by every apply_pending()
  bool closed_ = false;
  std::atomic<bool> pending_{false};
  std::atomic<std::thread::id> loop_thread_{};
  std::atomic<std::size_t> source_count_{0};
  std::atomic<std::uint64_t> wakeups_{0};
};

}  // namespace mh::core
