// The hub thread's wake-up (core::Waker): a notify before the wait, while awake or while
// asleep is never lost; a wait without one times out; many producers at once.
#include "core/waker.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

namespace mh::core {
namespace {

using namespace std::chrono_literals;

TEST(Waker, NotifyBeforeTheWaitIsKept) {
  Waker w;
  w.notify();
  w.notify();  // coalesced
  EXPECT_TRUE(w.wait_for(10s));
  EXPECT_FALSE(w.wait_for(1ms));  // consumed by the first wait
}

TEST(Waker, WaitWithoutNotifyTimesOut) {
  Waker w;
  EXPECT_FALSE(w.wait_for(5ms));
}

TEST(Waker, NotifyFromAnotherThreadWakesTheSleeper) {
  Waker w;
  std::atomic<bool> ready{false};
  std::jthread producer([&] {
    while (!ready.load()) std::this_thread::yield();
    w.notify();
  });
  ready = true;
  EXPECT_TRUE(w.wait_for(30s));  // a lost wake-up would time out instead
}

// Producers publish into their own counters and notify, as trackers do through their
// rings; the consumer drains, then waits. With a long timeout, any wait that times out
// while work is still coming is a lost wake-up.
TEST(Waker, ManyProducersLoseNoWakeUp) {
  constexpr int kProducers = 4, kItems = 20000;
  Waker w;
  std::vector<std::atomic<int>> published(kProducers);
  std::vector<std::jthread> producers;
  for (int p = 0; p < kProducers; ++p)
    producers.emplace_back([&, p] {
      for (int i = 0; i < kItems; ++i) {
        published[static_cast<std::size_t>(p)].store(i + 1, std::memory_order_release);
        w.notify();
        if (i % 64 == 0) std::this_thread::yield();
      }
    });
  int timeouts = 0;
  for (;;) {
    int seen = 0;
    for (auto& c : published) seen += c.load(std::memory_order_acquire);
    if (seen == kProducers * kItems) break;
    if (!w.wait_for(5s)) ++timeouts;
    ASSERT_LT(timeouts, 1) << "a wait timed out with " << kProducers * kItems - seen << " items unseen";
  }
}


}  // namespace
}  // namespace mh::core
