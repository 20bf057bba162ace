// Test helper: waits for a condition that depends on wall-clock data arriving (frames from
// a running hub or tracker), polling it, with a timeout so a broken build fails, not hangs.
#pragma once

#include <chrono>
#include <thread>

namespace mh::testing {

template <typename F>
bool wait_until(F cond, std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!cond()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

}  // namespace mh::testing
