#include "net/udp_receiver.hpp"

#include <fmt/format.h>
#include <poll.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "core/time.hpp"

namespace mh::net {

DatagramBatch::DatagramBatch(std::size_t max_datagram_bytes, std::size_t capacity)
    : max_bytes_(max_datagram_bytes),
      capacity_(capacity < 1 ? 1 : capacity),
      storage_(std::make_unique<std::uint8_t[]>(max_bytes_ * capacity_)),
      headers_(std::make_unique<mmsghdr[]>(capacity_)),
      iovecs_(std::make_unique<iovec[]>(capacity_)),
      addresses_(std::make_unique<sockaddr_in[]>(capacity_)),
      datagrams_(std::make_unique<Datagram[]>(capacity_)) {
  for (std::size_t i = 0; i < capacity_; ++i) {
    iovecs_[i] = {storage_.get() + i * max_bytes_, max_bytes_};
    datagrams_[i].data = storage_.get() + i * max_bytes_;
  }
}

RecvStatus DatagramBatch::receive(UdpSocket& socket, std::chrono::milliseconds timeout, int wake_fd) noexcept {
  count_ = 0;
  drained_ = true;
  if (timeout.count() > 0) {
    pollfd p[2] = {{socket.fd(), POLLIN, 0}, {wake_fd, POLLIN, 0}};
    const int rc = ::poll(p, wake_fd >= 0 ? 2 : 1, static_cast<int>(timeout.count()));
    if (rc == 0 || (rc < 0 && errno == EINTR)) return RecvStatus::Timeout;  // caller re-checks its stop token
    if (rc < 0) {
      error_ = errno;
      return RecvStatus::Error;
    }
    // Woken by the stop fd with nothing to read: the caller sees the stop request.
    if ((p[0].revents & (POLLIN | POLLERR)) == 0) return RecvStatus::Timeout;
  }
  // The kernel overwrites msg_namelen and msg_flags, so the headers are reset per call.
  for (std::size_t i = 0; i < capacity_; ++i) {
    msghdr& h = headers_[i].msg_hdr;
    h = msghdr{};
    h.msg_name = &addresses_[i];
    h.msg_namelen = sizeof(sockaddr_in);
    h.msg_iov = &iovecs_[i];
    h.msg_iovlen = 1;
  }
  int n;
  do {
    // MSG_TRUNC: msg_len is the real datagram length, so oversize is visible.
    n = ::recvmmsg(socket.fd(), headers_.get(), static_cast<unsigned>(capacity_), MSG_DONTWAIT | MSG_TRUNC, nullptr);
  } while (n < 0 && errno == EINTR);
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK) return RecvStatus::Timeout;
    error_ = errno;
    return RecvStatus::Error;
  }
  if (n == 0) return RecvStatus::Timeout;
  const std::int64_t arrival = core::now_ns();
  count_ = static_cast<std::size_t>(n);
  drained_ = count_ < capacity_;
  for (std::size_t i = 0; i < count_; ++i) {
    Datagram& d = datagrams_[i];
    d.datagram_size = headers_[i].msg_len;
    d.truncated = (headers_[i].msg_hdr.msg_flags & MSG_TRUNC) != 0 || d.datagram_size > max_bytes_;
    d.size = d.datagram_size < max_bytes_ ? d.datagram_size : max_bytes_;
    d.from = Endpoint::from_sockaddr(addresses_[i]);
    d.arrival_ns = arrival;
  }
  total_.store(total_.load(std::memory_order_relaxed) + count_, std::memory_order_relaxed);
  return RecvStatus::Ok;
}

UdpSocket bind_tracker_socket(const BindOptions& options, const BindKeys& keys) {
  try {
    return UdpSocket::bind_receiver(options);
  } catch (const NetError& e) {
    using Field = NetError::Field;
    const char* key = keys.port;
    switch (e.field()) {
      case Field::Address: key = keys.address; break;
      case Field::MulticastGroup: key = keys.multicast_group; break;
      case Field::MulticastInterface: key = keys.multicast_interface; break;
      case Field::Port:
      case Field::None: break;
    }
    if (e.port_in_use()) throw core::UnavailableError(key, e.what());
    throw core::ConfigError(key, e.what());
  }
}

void discard_queued(UdpSocket& socket) noexcept {
  char drop[64];
  for (int i = 0; i < 100000; ++i) {
    const auto r = socket.recv(drop, sizeof(drop), std::chrono::milliseconds(0));
    if (r.status == RecvStatus::Timeout || r.status == RecvStatus::Error) break;
  }
}

void report_oversized(core::TrackerContext& ctx, const Datagram& d) {
  char why[96];
  char ip[16];
  const auto res = fmt::format_to_n(why, sizeof(why) - 1, "oversized datagram ({} bytes) from {}:{}", d.datagram_size,
                                    d.from.format_ip(ip, sizeof(ip)), d.from.port);
  *res.out = '\0';
  ctx.report_malformed(why);
}

void report_receive_error(core::TrackerContext& ctx, int error) {
  char why[128];
  const auto res = fmt::format_to_n(why, sizeof(why) - 1, "receive failed: {}", std::strerror(error));
  *res.out = '\0';
  ctx.report_error(why);
}

void throw_receive_failed(int error) {
  throw NetError(std::string("receive keeps failing: ") + std::strerror(error), NetError::Field::None, error);
}

}  // namespace mh::net

namespace mh::net {

namespace {
constexpr std::int64_t kErrorPauseNs = 10'000'000;  // a socket error mutes the socket this long

// Errors a UDP socket reports for an ICMP message about a peer it sent to: the peer's
// problem, not the socket's.
bool peer_error(int error) { return error == ECONNREFUSED || error == EHOSTUNREACH || error == ENETUNREACH; }
}  // namespace

DatagramSource::DatagramSource(core::TrackerContext& ctx, std::span<UdpSocket* const> sockets, DatagramBatch& batch)
    : ctx_(ctx), batch_(batch) {
  for (UdpSocket* s : sockets) {
    if (socket_count_ == kMaxLoopSockets) throw std::logic_error("receive_loop: too many sockets");
    sockets_[socket_count_].socket = s;
    sockets_[socket_count_].fd = fds_[socket_count_] = s->fd();
    ++socket_count_;
  }
}

std::int64_t DatagramSource::deadline() const { return std::min(handler_deadline_, unmute_at_); }

void DatagramSource::schedule(std::int64_t now_ns, std::chrono::milliseconds wait) {
  // Saturating: a wait of years is no wait at all, not a deadline in the past.
  constexpr std::int64_t kMaxWaitMs = std::int64_t{1} << 40;  // ~35 years
  if (wait == kWaitForever || wait.count() >= kMaxWaitMs) handler_deadline_ = core::kNoDeadline;
  else handler_deadline_ = now_ns + std::max<std::int64_t>(wait.count(), 0) * 1'000'000;
}

void DatagramSource::fail(int error, std::string what) {
  {
    std::lock_guard lock(park_mutex_);
    failure_ = std::move(what);
    failed_.store(error ? error : -1, std::memory_order_release);
  }
  park_cv_.notify_all();
  // Out of the epoll set: an unread socket error would otherwise be reported every pass
  // until the tracker thread detaches.
  for (std::size_t i = 0; i < socket_count_; ++i) loop_->watch(*this, fds_[i], false);
  handler_deadline_ = unmute_at_ = core::kNoDeadline;
}

void DatagramSource::on_readable(int fd, std::int64_t now_ns) {
  if (failed_.load(std::memory_order_relaxed)) return;
  Socket* sock = nullptr;
  for (std::size_t i = 0; i < socket_count_; ++i)
    if (sockets_[i].fd == fd) sock = &sockets_[i];
  if (!sock) return;
  try {
    RecvStatus st = batch_.receive(*sock->socket, std::chrono::milliseconds(0));
    while (st == RecvStatus::Error && peer_error(batch_.error()))
      st = batch_.receive(*sock->socket, std::chrono::milliseconds(0));
    if (st == RecvStatus::Error) {
      handler_error();
      report_receive_error(ctx_, batch_.error());
      if (++sock->errors_in_a_row >= kMaxConsecutiveReceiveErrors) {
        fail(batch_.error(), {});
        return;
      }
      // A persistent socket error must not spin the loop: this socket pauses, the others run.
      loop_->watch(*this, fd, false);
      sock->unmute_at = now_ns + kErrorPauseNs;
      unmute_at_ = std::min(unmute_at_, sock->unmute_at);
      schedule(now_ns, handler_wait());
      return;
    }
    sock->errors_in_a_row = 0;
    if (st == RecvStatus::Timeout) return;  // readable, but another reader or a bad checksum took it
    for (const Datagram& d : batch_) {
      if (d.truncated) report_oversized(ctx_, d);
      else handler_datagram(d);
    }
    std::chrono::milliseconds wait = handler_wait();
    // Nothing more queued and nothing worth waiting for: the frame is complete now.
    if (batch_.drained() && wait.count() == 0) {
      handler_idle();
      wait = handler_wait();
    }
    schedule(now_ns, wait);
    // A full batch leaves more queued: the loop reports the socket again at once, before a
    // zero wait's deadline (1 ms later) would end the frame.
    if (handler_deadline_ <= now_ns) handler_deadline_ = now_ns + 1'000'000;
  } catch (const std::exception& e) {
    fail(0, e.what());
  }
}

void DatagramSource::on_deadline(std::int64_t now_ns) {
  if (failed_.load(std::memory_order_relaxed)) return;
  try {
    if (unmute_at_ <= now_ns) {
      unmute_at_ = core::kNoDeadline;
      for (std::size_t i = 0; i < socket_count_; ++i) {
        Socket& sock = sockets_[i];
        if (sock.unmute_at <= now_ns) {
          sock.unmute_at = core::kNoDeadline;
          loop_->watch(*this, sock.fd, true);
        }
        unmute_at_ = std::min(unmute_at_, sock.unmute_at);
      }
    }
    if (handler_deadline_ <= now_ns) {
      handler_idle();
      schedule(now_ns, handler_wait());
      // A handler that still wants zero wait is asked again in a millisecond, not spun.
      if (handler_deadline_ <= now_ns) handler_deadline_ = now_ns + 1'000'000;
    }
  } catch (const std::exception& e) {
    fail(0, e.what());
  }
}

void DatagramSource::serve() {
  const std::span<const int> fds(fds_, socket_count_);
  schedule(core::now_ns(), handler_wait());  // the handler's first wait
  if (core::EventLoop* hub_loop = ctx_.event_loop()) {
    loop_ = hub_loop;
    ctx_.set_publish_quietly(true);
    const int err = hub_loop->attach(*this, fds);
    if (err == 0) {
      {
        std::unique_lock lock(park_mutex_);
        park_cv_.wait(lock, ctx_.stop_token(), [&] { return failed_.load(std::memory_order_acquire) != 0; });
      }
      hub_loop->detach(*this);
    }
    ctx_.set_publish_quietly(false);
    if (err != 0 && err != ESHUTDOWN) throw_receive_failed(err);
    if (err == 0) {
      if (const int f = failed_.load(std::memory_order_acquire)) {
        if (!failure_.empty()) throw std::runtime_error(failure_);
        throw_receive_failed(f);
      }
      return;
    }
  }
  // No hub loop (a tracker run on its own, or the hub's loop closed): serve from here.
  core::Waker waker;
  core::EventLoop own(waker);
  own.claim_thread();
  loop_ = &own;
  if (const int err = own.attach(*this, fds)) throw_receive_failed(err);
  std::stop_callback wake(ctx_.stop_token(), [&waker] { waker.notify(); });
  while (!ctx_.stop_requested() && failed_.load(std::memory_order_relaxed) == 0) own.run_once(core::kNoDeadline);
  own.detach(*this);
  if (const int f = failed_.load(std::memory_order_acquire)) {
    if (!failure_.empty()) throw std::runtime_error(failure_);
    throw_receive_failed(f);
  }
}

}  // namespace mh::net
