// The hub's network loop (core::EventLoop): readiness and deadlines reach the right
// source on the loop thread, a notify ends a wait, and attach/detach from other threads
// are safe (after detach() returns the source is never called again).
#include "core/event_loop.hpp"

#include <gtest/gtest.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <thread>
#include <utility>
#include <vector>

#include "core/time.hpp"

namespace mh::core {
namespace {

using namespace std::chrono_literals;

// An eventfd source: counts readable reports and deadlines, drains on readable.
class CountingSource : public EventLoop::Source {
 public:
  CountingSource() : fd(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) {}
  ~CountingSource() override { ::close(fd); }
  void signal() const {
    const std::uint64_t one = 1;
    [[maybe_unused]] auto n = ::write(fd, &one, sizeof one);
  }
  void on_readable(int which, std::int64_t) override {
    EXPECT_EQ(which, fd);
    if (drain) {
      std::uint64_t v;
      [[maybe_unused]] auto n = ::read(fd, &v, sizeof v);
    }
    readable.fetch_add(1);
    thread = std::this_thread::get_id();
  }
  void on_deadline(std::int64_t now) override {
    deadlines.fetch_add(1);
    late_ns = now - due;
    due = kNoDeadline;
  }
  std::int64_t deadline() const override { return due; }

  int fd;
  bool drain = true;
  std::atomic<int> readable{0}, deadlines{0};
  std::int64_t due = kNoDeadline;
  std::int64_t late_ns = 0;
  std::thread::id thread;
};

TEST(EventLoop, ReadableDescriptorIsDispatchedToItsSourceThenAfterDispatchRuns) {
  Waker waker;
  EventLoop loop(waker);
  CountingSource a, b;
  int order = 0, after_at = -1;
  loop.set_after_dispatch([&] { after_at = order++; });
  ASSERT_EQ(loop.attach(a, {&a.fd, 1}), 0);
  ASSERT_EQ(loop.attach(b, {&b.fd, 1}), 0);
  b.signal();
  const std::int64_t until = now_ns() + seconds_to_ns(10);
  while (b.readable.load() == 0 && now_ns() < until) loop.run_once(until);
  EXPECT_EQ(b.readable.load(), 1);
  EXPECT_EQ(a.readable.load(), 0);
  EXPECT_EQ(b.thread, std::this_thread::get_id());
  EXPECT_EQ(after_at, 0);
  EXPECT_EQ(loop.sources(), 2u);
}

TEST(EventLoop, AfterDispatchKnowsHowManySourcesThePassFoundReadable) {
  Waker waker;
  EventLoop loop(waker);
  CountingSource a, b;
  std::vector<std::pair<std::size_t, std::size_t>> seen;  // (ready, dispatched) per call
  loop.set_after_dispatch([&] { seen.emplace_back(loop.ready_in_pass(), loop.dispatched_in_pass()); });
  ASSERT_EQ(loop.attach(a, {&a.fd, 1}), 0);
  ASSERT_EQ(loop.attach(b, {&b.fd, 1}), 0);
  a.signal();
  b.signal();
  const std::int64_t until = now_ns() + seconds_to_ns(10);
  while (seen.empty() && now_ns() < until) loop.run_once(until);
  ASSERT_EQ(seen.size(), 2u);  // both readable before the pass: one epoll_wait reports both
  EXPECT_EQ(seen[0], std::make_pair(std::size_t{2}, std::size_t{1}));
  EXPECT_EQ(seen[1], std::make_pair(std::size_t{2}, std::size_t{2}));
}

TEST(EventLoop, SourceDeadlineEndsTheWaitWithoutReadiness) {
  Waker waker;
  EventLoop loop(waker);
  CountingSource a;
  a.due = now_ns() + 20'000'000;  // 20 ms
  ASSERT_EQ(loop.attach(a, {&a.fd, 1}), 0);
  const std::int64_t until = now_ns() + seconds_to_ns(10);
  while (a.deadlines.load() == 0 && now_ns() < until) loop.run_once(until);
  EXPECT_EQ(a.deadlines.load(), 1);
  EXPECT_GE(a.late_ns, 0);
  EXPECT_LT(now_ns(), until);  // the 10 s bound was not what ended it
}

TEST(EventLoop, NotifyFromAnotherThreadEndsAWaitAndIsReported) {
  Waker waker;
  EventLoop loop(waker);
  std::atomic<bool> waiting{false};
  std::jthread notifier([&] {
    while (!waiting.load()) std::this_thread::yield();
    waker.notify();
  });
  waiting = true;
  const std::int64_t until = now_ns() + seconds_to_ns(30);
  bool notified = false;
  while (!notified && now_ns() < until) notified = loop.run_once(until);
  EXPECT_TRUE(notified);  // a lost wake-up would wait out the 30 s instead
}

TEST(EventLoop, DetachFromAnotherThreadWaitsForTheLoopAndNoCallbackFollows) {
  Waker waker;
  EventLoop loop(waker);
  CountingSource a;
  a.drain = false;  // stays readable: reported on every pass
  std::atomic<bool> stop{false};
  std::jthread loop_thread([&] {
    while (!stop.load()) loop.run_once(now_ns() + 5'000'000);
    loop.close();
  });
  ASSERT_EQ(loop.attach(a, {&a.fd, 1}), 0);
  a.signal();
  while (a.readable.load() < 100) std::this_thread::yield();
  loop.detach(a);
  const int after = a.readable.load();
  std::this_thread::sleep_for(20ms);  // passes run meanwhile; none may call `a`
  EXPECT_EQ(a.readable.load(), after);
  EXPECT_EQ(loop.sources(), 0u);
  stop = true;
}

TEST(EventLoop, WatchOffSilencesADescriptorUntilWatchOn) {
  Waker waker;
  EventLoop loop(waker);
  CountingSource a;
  a.drain = false;
  ASSERT_EQ(loop.attach(a, {&a.fd, 1}), 0);
  a.signal();
  loop.run_once(now_ns() + seconds_to_ns(1));
  ASSERT_EQ(a.readable.load(), 1);
  loop.watch(a, a.fd, false);
  loop.run_once(now_ns() + 10'000'000);  // still readable, but muted: the wait times out
  EXPECT_EQ(a.readable.load(), 1);
  loop.watch(a, a.fd, true);
  loop.run_once(now_ns() + seconds_to_ns(1));
  EXPECT_EQ(a.readable.load(), 2);
}

TEST(EventLoop, BadDescriptorIsRefusedAndAClosedLoopRefusesAttach) {
  Waker waker;
  EventLoop loop(waker);
  CountingSource a;
  const int bad = -1;
  EXPECT_EQ(loop.attach(a, {&bad, 1}), EBADF);
  EXPECT_EQ(loop.sources(), 0u);
  // A good descriptor before the bad one is not served either, readable or not.
  const int fds[2] = {a.fd, bad};
  a.signal();
  EXPECT_EQ(loop.attach(a, fds), EBADF);
  loop.run_once(now_ns() + 10'000'000);
  EXPECT_EQ(a.readable.load(), 0);
  EXPECT_EQ(loop.sources(), 0u);
  loop.close();
  EXPECT_EQ(loop.attach(a, {&a.fd, 1}), ESHUTDOWN);
  loop.detach(a);  // unknown and closed: returns at once
}

}  // namespace
}  // namespace mh::core
