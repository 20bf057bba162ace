// Loopback UDP for tests: a sender from an ephemeral port to a tracker (or socket) under
// test on 127.0.0.1:port, and a receiver bound to an ephemeral loopback port.
// Header-only; for tests only. Thread-compatible (one thread at a time).
#pragma once

#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "net/udp_socket.hpp"

namespace mh::testing {

// A receiving socket on 127.0.0.1, any free port (read it back with local_endpoint()).
inline net::UdpSocket loopback_receiver() {
  net::BindOptions o;
  o.address = "127.0.0.1";
  o.port = 0;
  return net::UdpSocket::bind_receiver(o);
}

class LoopbackSender {
 public:
  explicit LoopbackSender(std::uint16_t port)
      : to_(net::resolve_host("127.0.0.1", port)), socket_(net::UdpSocket::open_sender({}, std::span(&to_, 1))) {}

  // One datagram; a failed send fails the calling test.
  void send(const void* data, std::size_t size) {
    ASSERT_EQ(socket_.send_to(data, size, to_).status, net::SendStatus::Ok);
  }
  template <typename Byte>
  void send(const std::vector<Byte>& datagram) {
    send(datagram.data(), datagram.size());
  }
  // Each datagram in order, back to back.
  template <typename Byte>
  void send(const std::vector<std::vector<Byte>>& datagrams) {
    for (const auto& d : datagrams) send(d);
  }

  // The sender's own port: what the tracker sees as the source.
  std::uint16_t port() const { return socket_.local_endpoint().port; }

 private:
  net::Endpoint to_;
  net::UdpSocket socket_;
};

}  // namespace mh::testing
