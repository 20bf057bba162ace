// Batched UDP receive (recvmmsg) and the receive loop the UDP trackers share: wait with a
// timeout, take every queued datagram in one syscall, report oversized datagrams and
// socket errors the same way, hand each datagram to the tracker's decoder.
//
// Thread-safety: a DatagramBatch and the loop's handler run on one thread at a time (the
// hub's network loop, or the tracker thread without one); datagrams() may be read from
// any thread. Nothing here allocates after the DatagramBatch is built, takes
// a lock or logs per datagram (problems go through TrackerContext's rate-limited reports).
#pragma once

#include <sys/socket.h>

#include <atomic>
#include <chrono>
#include <concepts>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <string>

#include "core/event_loop.hpp"
#include "core/tracker.hpp"
#include "net/udp_socket.hpp"

namespace mh::net {

// One received datagram, valid until the next receive() on its batch.
struct Datagram {
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;           // bytes in `data`
  std::size_t datagram_size = 0;  // the datagram's real size (> size when truncated)
  bool truncated = false;         // larger than the batch's per-datagram capacity
  Endpoint from;
  std::int64_t arrival_ns = 0;    // steady clock, when the receive call returned
  const char* chars() const { return reinterpret_cast<const char*>(data); }
};

// Up to `capacity` datagrams of at most `max_datagram_bytes` each, received with one
// recvmmsg. Buffers are allocated once, here.
class DatagramBatch {
 public:
  DatagramBatch(std::size_t max_datagram_bytes, std::size_t capacity);

  // Waits up to `timeout` (0 = do not wait) for the socket to become readable, then takes
  // what is queued, up to capacity(). Ok with size() >= 1, Timeout (nothing queued) or
  // Error (`error()` = errno). Never Truncated: truncation is per datagram. The wait also
  // ends, as a Timeout, as soon as `wake_fd` (if >= 0) is readable: the tracker context's
  // stop_fd(), so a stop request does not wait out the timeout.
  RecvStatus receive(UdpSocket& socket, std::chrono::milliseconds timeout, int wake_fd = -1) noexcept;

  std::size_t size() const { return count_; }
  std::size_t capacity() const { return capacity_; }
  const Datagram& operator[](std::size_t i) const { return datagrams_[i]; }
  const Datagram* begin() const { return datagrams_.get(); }
  const Datagram* end() const { return datagrams_.get() + count_; }
  // True when the last receive() took fewer than capacity(): the socket was empty then,
  // so a zero-timeout receive right now would very likely find nothing.
  bool drained() const { return drained_; }
  int error() const { return error_; }
  // Datagrams received since construction (oversized ones included). Any thread.
  std::uint64_t datagrams() const { return total_.load(std::memory_order_relaxed); }

 private:
  std::size_t max_bytes_, capacity_;
  std::unique_ptr<std::uint8_t[]> storage_;
  std::unique_ptr<mmsghdr[]> headers_;
  std::unique_ptr<iovec[]> iovecs_;
  std::unique_ptr<sockaddr_in[]> addresses_;
  std::unique_ptr<Datagram[]> datagrams_;
  std::size_t count_ = 0;
  bool drained_ = true;
  int error_ = 0;
  std::atomic<std::uint64_t> total_{0};
};

// The config keys a tracker gives the BindOptions fields, so a bind error is reported
// under the key the user wrote (a bad `host` under "host", not "port").
struct BindKeys {
  const char* address = "host";
  const char* port = "port";
  const char* multicast_group = "multicast_group";
  const char* multicast_interface = "multicast_interface";
};

// UdpSocket::bind_receiver for a tracker's factory: a failure becomes a core::ConfigError
// naming the key of the value at fault, except a port held by another socket, which is a
// core::UnavailableError (the hub keeps such a tracker and retries it; the others run).
UdpSocket bind_tracker_socket(const BindOptions& options, const BindKeys& keys = {});

// Drops every datagram queued on `socket` (bounded), e.g. stale ones from before a restart.
void discard_queued(UdpSocket& socket) noexcept;

// The shared reports, so every UDP tracker words them alike.
// "oversized datagram (N bytes) from a.b.c.d:port", counted as malformed.
void report_oversized(core::TrackerContext& ctx, const Datagram& d);
// "receive failed: <strerror>" as the tracker's last error.
void report_receive_error(core::TrackerContext& ctx, int error);
// Throws NetError "receive keeps failing: <strerror>" (receive_loop's give-up).
[[noreturn]] void throw_receive_failed(int error);

// A handler's wait() when it has nothing to time out (no frame open, nothing to expire):
// the tracker costs no wake-up until a datagram arrives.
inline constexpr std::chrono::milliseconds kWaitForever = std::chrono::milliseconds::max();

// What receive_loop() needs from a tracker:
//   wait()                 how long to wait for the next datagram now (0 = only take what is
//                          queued, kWaitForever = no timeout); asked after every batch
//   on_datagram(d)         one datagram that fits (decode, group, publish)
//   on_idle()              the wait ended with nothing queued (publish what is grouped)
// and optionally
//   on_error()             before a socket error is reported (default: on_idle())
template <typename H>
concept DatagramHandler = requires(H h, const Datagram& d) {
  { h.wait() } -> std::convertible_to<std::chrono::milliseconds>;
  h.on_datagram(d);
  h.on_idle();
};

// Socket errors in a row (10 ms apart) after which the socket counts as broken: about 1 s.
inline constexpr int kMaxConsecutiveReceiveErrors = 100;
// Sockets one receive_loop serves (a data and a command channel, say).
inline constexpr std::size_t kMaxLoopSockets = 4;

// The handler-independent part of receive_loop(): a core::EventLoop source over the
// tracker's sockets. One recvmmsg per readable socket per pass (so a flooding socket
// cannot starve the others, and the hub drains what was published after each), oversized
// datagrams and socket errors reported alike for every tracker, the handler's wait() as
// the source's deadline. An ICMP error a socket reports for a peer it sent to (a NatNet
// server not up yet) is no socket failure. A socket that fails for about a second, or a
// handler that throws, ends the tracker (NetError), so the hub retries it with a fresh one.
class DatagramSource : public core::EventLoop::Source {
 public:
  DatagramSource(core::TrackerContext& ctx, std::span<UdpSocket* const> sockets, DatagramBatch& batch);
  // Serves the sockets until a stop request: from the context's event loop (the hub's;
  // this thread parks) or, without one, from a loop on this thread. Throws NetError when
  // a socket keeps failing, and what the handler threw otherwise.
  void serve();

  void on_readable(int fd, std::int64_t now_ns) final;
  void on_deadline(std::int64_t now_ns) final;
  std::int64_t deadline() const final;

 protected:
  virtual std::chrono::milliseconds handler_wait() = 0;
  virtual void handler_datagram(const Datagram& d) = 0;
  virtual void handler_idle() = 0;
  virtual void handler_error() = 0;

 private:
  void schedule(std::int64_t now_ns, std::chrono::milliseconds wait);  // the handler's next deadline
  void fail(int error, std::string what);

  core::TrackerContext& ctx_;
  // Per socket: a socket error mutes it for a moment (until unmute_at_); errors in a row.
  struct Socket {
    UdpSocket* socket = nullptr;
    int fd = -1;
    std::int64_t unmute_at = core::kNoDeadline;
    int errors_in_a_row = 0;
  };
  Socket sockets_[kMaxLoopSockets];
  int fds_[kMaxLoopSockets] = {};
  std::size_t socket_count_ = 0;
  DatagramBatch& batch_;
  core::EventLoop* loop_ = nullptr;
  std::int64_t handler_deadline_ = core::kNoDeadline;
  std::int64_t unmute_at_ = core::kNoDeadline;  // the earliest of the sockets'
  // Failure, set on the loop's thread, seen by the parked tracker thread.
  std::atomic<int> failed_{0};
  std::string failure_;
  std::mutex park_mutex_;
  std::condition_variable_any park_cv_;
};

template <DatagramHandler H>
class HandlerSource final : public DatagramSource {
 public:
  HandlerSource(core::TrackerContext& ctx, std::span<UdpSocket* const> sockets, DatagramBatch& batch, H& handler)
      : DatagramSource(ctx, sockets, batch), handler_(handler) {}

 private:
  std::chrono::milliseconds handler_wait() override { return handler_.wait(); }
  void handler_datagram(const Datagram& d) override { handler_.on_datagram(d); }
  void handler_idle() override { handler_.on_idle(); }
  void handler_error() override {
    if constexpr (requires { handler_.on_error(); }) handler_.on_error();
    else handler_.on_idle();
  }
  H& handler_;
};

// Receives on `sockets` until ctx.stop_requested(). Oversized datagrams and errors are
// reported here; everything else goes to `handler` in arrival order per socket. A zero
// wait right after a batch that drained the socket counts as idle without another
// syscall. With the hub's event loop in the context the handler runs on the hub thread
// and the calling thread parks; a stop request ends either at once. A socket that fails
// on every receive for about a second throws NetError, so the hub replaces the tracker
// with a fresh one (new socket) after its backoff.
template <DatagramHandler H>
void receive_loop(core::TrackerContext& ctx, std::span<UdpSocket* const> sockets, DatagramBatch& batch, H& handler) {
  HandlerSource<H> source(ctx, sockets, batch, handler);
  source.serve();
}

template <DatagramHandler H>
void receive_loop(core::TrackerContext& ctx, UdpSocket& socket, DatagramBatch& batch, H& handler) {
  UdpSocket* sockets[1] = {&socket};
  receive_loop(ctx, std::span<UdpSocket* const>(sockets), batch, handler);
}

}  // namespace mh::net
