#include "core/event_loop.hpp"

#include <sys/epoll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <stdexcept>

#include "core/time.hpp"

namespace mh::core {

namespace {
constexpr int kMaxEvents = 64;  // per epoll_wait; more ready descriptors wait one pass
}

EventLoop::EventLoop(Waker& waker) : waker_(waker), epoll_fd_(::epoll_create1(EPOLL_CLOEXEC)) {
  if (epoll_fd_ < 0) throw std::runtime_error("epoll_create1 failed");
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.ptr = nullptr;  // the waker
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, waker_.fd(), &ev) != 0) {
    ::close(epoll_fd_);
    throw std::runtime_error("epoll_ctl on the waker failed");
  }
}

EventLoop::~EventLoop() { ::close(epoll_fd_); }

int EventLoop::attach(Source& source, std::span<const int> fds) {
  auto owned = std::make_unique<Entry>();
  Entry* entry = owned.get();
  entry->source = &source;
  std::lock_guard lock(mutex_);
  if (closed_) return ESHUTDOWN;
  // Queued before the descriptors are registered: an event for one of them makes the loop
  // apply pending attaches (waiting for this lock) before it dispatches the event.
  pending_attach_.push_back(std::move(owned));
  pending_.store(true, std::memory_order_release);
  for (const int fd : fds) {
    auto reg = std::make_unique<Registration>(Registration{entry, fd});
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.ptr = reg.get();
    if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd, &ev) != 0) {
      const int err = errno;
      // The loop may already hold events of the descriptors registered so far: the entry
      // goes to it dead, and it frees the entry after its pass.
      for (auto& r : entry->regs) {
        ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, r->fd, nullptr);
        r->live = false;
      }
      entry->dead = true;
      return err;
    }
    entry->regs.push_back(std::move(reg));
  }
  source_count_.fetch_add(1, std::memory_order_relaxed);
  waker_.notify();
  return 0;
}

void EventLoop::detach(Source& source) {
  std::unique_lock lock(mutex_);
  if (closed_ || loop_thread_.load(std::memory_order_relaxed) == std::this_thread::get_id()) {
    remove(source);
    return;
  }
  // The loop applies it (with any attach of it still pending) at its next pass.
  pending_detach_.push_back(&source);
  const auto gen = detach_generation_;
  pending_.store(true, std::memory_order_release);
  waker_.notify();
  acked_.wait(lock, [&] { return detach_generation_ != gen || closed_; });
  if (closed_) remove(source);  // closed before it got to this one
}

void EventLoop::remove(Source& source) {
  for (auto& pending : pending_attach_)  // attached, never applied
    if (pending->source == &source && !pending->dead) entries_.push_back(std::move(pending));
  std::erase(pending_attach_, nullptr);
  for (auto it = entries_.begin(); it != entries_.end(); ++it) {
    if ((*it)->source != &source) continue;
    for (auto& r : (*it)->regs) {
      if (r->watched) ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, r->fd, nullptr);
      r->live = false;
    }
    graveyard_.push_back(std::move(*it));
    entries_.erase(it);
    source_count_.fetch_sub(1, std::memory_order_relaxed);
    return;
  }
}

void EventLoop::watch(Source& source, int fd, bool on) {
  for (auto& e : entries_) {
    if (e->source != &source) continue;
    for (auto& r : e->regs) {
      if (r->fd != fd || r->watched == on) continue;
      // Removed, not just given no events: epoll reports a pending socket error (EPOLLERR)
      // whatever the event mask says.
      epoll_event ev{};
      ev.events = EPOLLIN;
      ev.data.ptr = r.get();
      ::epoll_ctl(epoll_fd_, on ? EPOLL_CTL_ADD : EPOLL_CTL_DEL, fd, on ? &ev : nullptr);
      r->watched = on;
    }
  }
}

void EventLoop::apply_pending() {
  {
    std::lock_guard lock(mutex_);
    for (auto& e : pending_attach_) {
      if (e->dead) {
        graveyard_.push_back(std::move(e));
        continue;
      }
      e->deadline = e->source->deadline();
      entries_.push_back(std::move(e));
    }
    pending_attach_.clear();
    for (Source* s : pending_detach_) remove(*s);
    pending_detach_.clear();
    ++detach_generation_;
    pending_.store(false, std::memory_order_relaxed);
  }
  acked_.notify_all();
}

void EventLoop::after_call(Entry& e) {
  e.deadline = e.source->deadline();
  if (after_dispatch_) after_dispatch_();
}

bool EventLoop::run_once(std::int64_t until_ns) {
  loop_thread_.store(std::this_thread::get_id(), std::memory_order_relaxed);
  if (pending_.load(std::memory_order_acquire)) apply_pending();

  std::int64_t now = now_ns();
  std::int64_t wake_at = until_ns;
  bool fired = false;
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    Entry& e = *entries_[i];
    if (e.deadline <= now) {
      e.source->on_deadline(now);
      ready_in_pass_ = dispatched_in_pass_ = 1;
      after_call(e);
      fired = true;
    }
    wake_at = std::min(wake_at, e.deadline);
  }

  // After a deadline's work the caller looks again before anything sleeps.
  int timeout_ms = 0;
  if (wake_at > now && !fired) {
    const std::int64_t ms = (wake_at - now + 999'999) / 1'000'000;
    timeout_ms = static_cast<int>(std::min<std::int64_t>(ms, INT_MAX));
  }
  const bool sleeping = timeout_ms > 0 && waker_.begin_sleep();
  bool notified = timeout_ms > 0 && !sleeping;  // begin_sleep consumed a pending notify
  epoll_event events[kMaxEvents];
  int n = ::epoll_wait(epoll_fd_, events, kMaxEvents, sleeping ? timeout_ms : 0);
  if (n < 0) n = 0;  // EINTR
  if (sleeping) wakeups_.fetch_add(1, std::memory_order_relaxed);
  if (pending_.load(std::memory_order_acquire)) apply_pending();

  bool waker_ready = false;
  ready_in_pass_ = static_cast<std::size_t>(n);
  dispatched_in_pass_ = 0;
  for (int i = 0; i < n; ++i) {
    auto* reg = static_cast<Registration*>(events[i].data.ptr);
    if (!reg) {
      waker_ready = true;
      --ready_in_pass_;
      continue;
    }
    if (!reg->live) {
      --ready_in_pass_;
      continue;
    }
    reg->entry->source->on_readable(reg->fd, now_ns());
    ++dispatched_in_pass_;
    after_call(*reg->entry);
  }
  if (sleeping) notified = waker_.end_sleep(waker_ready);
  else if (waker_ready) notified = waker_.end_sleep(true) || notified;  // a late eventfd write
  graveyard_.clear();
  return notified;
}

void EventLoop::close() {
  {
    std::lock_guard lock(mutex_);
    for (Source* s : pending_detach_) remove(*s);
    pending_detach_.clear();
    for (auto& e : pending_attach_)
      if (!e->dead) entries_.push_back(std::move(e));
    pending_attach_.clear();
    ++detach_generation_;
    closed_ = true;
    graveyard_.clear();
  }
  loop_thread_.store(std::thread::id{}, std::memory_order_relaxed);
  acked_.notify_all();
}

}  // namespace mh::core
