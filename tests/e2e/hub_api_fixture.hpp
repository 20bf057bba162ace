// End-to-end tests of `motionhub run`: free loopback ports, a minimal HTTP client and a fixture that
// starts the real executable on a config file and waits for its control API. Header-only.
#pragma once

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "support/free_port.hpp"
#include "support/hub_process.hpp"

namespace mh::testing {

using nlohmann::json;
using namespace std::chrono_literals;

// A minimal HTTP/1.1 client (Connection: close). Returns status and parsed JSON body;
// status 0 when the hub does not answer.
inline std::pair<int, json> http(int port, const std::string& method, const std::string& path, const std::string& body = "") {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return {0, json()};
  }
  std::string req = method + " " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n";
  if (!body.empty()) req += "Content-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) + "\r\n";
  req += "\r\n" + body;
  ::send(fd, req.data(), req.size(), 0);
  std::string resp;
  char buf[4096];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) resp.append(buf, static_cast<std::size_t>(n));
  ::close(fd);
  const auto sp = resp.find(' ');
  const auto hdr_end = resp.find("\r\n\r\n");
  if (sp == std::string::npos || hdr_end == std::string::npos) return {0, json()};
  std::string payload = resp.substr(hdr_end + 4);
  if (resp.find("Transfer-Encoding: chunked") != std::string::npos) {  // de-chunk
    std::string out;
    std::size_t pos = 0;
    while (pos < payload.size()) {
      const auto eol = payload.find("\r\n", pos);
      const auto len = std::stoul(payload.substr(pos, eol - pos), nullptr, 16);
      if (len == 0) break;
      out += payload.substr(eol + 2, len);
      pos = eol + 2 + len + 2;
    }
    payload = out;
  }
  return {std::stoi(resp.substr(sp + 1, 3)), json::parse(payload, nullptr, false)};
}

class HubApiTest : public ::testing::Test {
 protected:
  void start(const std::string& config_text, std::vector<std::string> extra = {}) {
    port = free_port(SOCK_STREAM);
    const auto cfg = dir.write("hub.toml", config_text);
    std::vector<std::string> args = {"run", cfg.string(), "--quiet", "--http", "127.0.0.1:" + std::to_string(port)};
    args.insert(args.end(), extra.begin(), extra.end());
    hub = std::make_unique<HubProcess>(MH_BINARY, args, dir.path() / "log.txt");
    for (int i = 0; i < 200 && http(port, "GET", "/api/status").first != 200; ++i) std::this_thread::sleep_for(25ms);
    ASSERT_EQ(http(port, "GET", "/api/status").first, 200) << hub->log();
  }
  TempDir dir{"mh_api"};
  int port = 0;
  std::unique_ptr<HubProcess> hub;
};

// Polls `pred` (every 25 ms) until it holds or `timeout` passes; returns whether it held.
inline bool await_true(const std::function<bool()>& pred, std::chrono::milliseconds timeout = 5000ms) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(25ms);
  }
  return true;
}

}  // namespace mh::testing
