// Hub-added latency and CPU of the real motionhub process, MMH OSC in to MMH OSC out,
// against a bare relay measured in the same run.
//
// Drives `motionhub run` with T mmh-osc trackers (one UDP port each) receiving S
// skeletons per tick at R Hz (optionally M malformed datagrams after each valid one, on
// the same port), its mmh-osc output sending back to this program, and measures per
// datagram: sent here -> received back here (loopback twice plus the hub).
//
// The relay, in the same run: a process forked from this driver (so it is scheduled as a
// separate process, like the hub, not as a sibling thread of the sender) with one thread
// owning T UDP sockets (epoll, level-triggered), recv -> sendto per datagram to the same
// destination, the same two loopback hops without any processing. It receives everything
// the hub receives and forwards only the datagrams that pass a cheap check (896 bytes,
// "#bundle" header, "/mh/skeleton/" address): every malformed datagram this driver sends
// fails that check, so relay and hub forward the same datagrams. The check runs in every
// shape. The ratios are taken against this relay. `--batch-relay` also measures a relay
// that drains each ready socket with recvmmsg and forwards with one sendmmsg (it batches
// only what queues on one socket: no gain with one datagram per port and tick).
//
// The hub's own histogram (datagram received -> datagram sent, inside the process) comes
// from its status at exit. CPU: the run time of every hub thread from
// /proc/<pid>/task/*/schedstat over the window, idle and loaded, and the number of times
// its threads were scheduled in (the third schedstat field: wake-ups plus preemptions);
// the relay process's figures under the same load are the baseline (the kernel's
// loopback work for a datagram is charged to whoever sends it, so it is in both). The
// driver's own send burst per tick (first to last send) is printed too. With 64-100
// datagrams per tick sent back to back, the single-threaded relay forwards the burst one
// datagram after the other (its p50 follows the burst), while the hub's many threads take
// the driver's CPU and stretch its burst (2-6x longer), which spreads the load it sees:
// compare shapes 3 and 4 with --spread too.
//
// Load shapes (issue 11), `--shape N`:
//   1: 1 port x 8 skeletons per tick, 120 Hz (one sender: a chained hub, an 8-performer rig)
//   2: 4 ports x 2 skeletons, 120 Hz
//   3: 16 ports x 4 skeletons, 120 Hz
//   4: 100 ports x 1 skeleton, 120 Hz
//   5: shape 1 plus 10 malformed datagrams after each valid one on the same port (80 per
//      tick: truncated skeletons, random bytes, a wrong address, oversized), which the hub
//      must count as malformed (status `malformed`, printed next to the number sent)
// --trackers/--skeletons/--rate/--malformed given as well override the preset. Each tick,
// every port's skeletons go out back to back (a burst, as a chained hub sends a frame);
// `--spread` sends port i's skeletons at i/T of the period instead (independent senders
// at their own phases, e.g. shape 4's 100 devices).
//
// Variants, each measured right after the plain hub run of the same binary in the same
// run, with the p50 difference to it printed (per run, then the median of those):
//   --fusion     a [[fusion]] group (id 2000, rate 0 = as data arrives) of trackers 1 and 2,
//                which receive the same bodies; also the round trip of the fused skeletons
//                (from the send of tracker 1's datagram of that body and tick) and the
//                added latency per fused skeleton (fused p50 - tracker 1's raw p50, same run)
//   --recorder   a recorder output (autostart, raw and output frames, OSC remote off) into
//                a temporary folder
//   --ws-client  the control server on a free loopback port and one WebSocket client
//                (Boost.Beast, in this process) on /ws subscribed to the live feed at
//                --ws-rate Hz (default 30, the console's rate)
//
// --idle-trackers N: only start the hub with N idle mmh-osc trackers (no sender) and
// report its CPU over --seconds (schedstat) and the SIGTERM-to-exit time.
//
// Before/after in one invocation: `--hub PATH` (repeatable) measures each binary in turn
// after the same relay (`--hub io:PATH`: PATH with [hub] network_thread = "io"), and `--runs N` repeats the whole sequence, printing each run and
// then the median over runs of every figure and of the per-run ratios and differences.
// The output is markdown; the command line and the load average are printed with it.
//
// Usage: bench_hub_latency [--shape 1-5] [--seconds 20] [--trackers 4] [--skeletons 2]
//                          [--rate 120] [--malformed 0] [--runs 1] [--hub PATH]...
//                          [--fusion] [--recorder] [--ws-client] [--ws-rate 30]
//                          [--batch-relay] [--spread] [--idle-trackers N]
#include <arpa/inet.h>
#include <netinet/in.h>
#include <fcntl.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <thread>
#include <vector>

#include "../bench_skeleton.hpp"
#include "net/mmh_protocol.hpp"
#include "support/free_port.hpp"
#include "support/hub_process.hpp"

namespace {

using namespace mh;
using Clock = std::chrono::steady_clock;

std::int64_t now_ns() { return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count(); }

constexpr int kFusionId = 2000;         // the fused skeletons' tracker id (wire id 2000xxx)
constexpr float kStepPerFrame = 0.01f;  // m the bodies move along x per tick: the tick travels in HIPS.x
constexpr float kBodySpacing = 2.0f;    // m between the bodies of one tracker along z: the body index

struct Options {
  double seconds = 20;
  int trackers = 4;
  int skeletons = 2;
  double rate = 120;
  int malformed = 0;  // malformed datagrams after each valid one, same port
  bool spread = false;  // each port at its own phase of the tick instead of all at once
  int runs = 1;
  int shape = 0;
  bool fusion = false, recorder = false, ws_client = false;
  bool batch_relay = false;  // also measure the recvmmsg/sendmmsg relay
  double ws_rate = 30;
  int idle_trackers = 0;
  std::vector<std::string> hubs;  // empty: the motionhub built with this driver
};

struct Variant {
  bool fusion = false, recorder = false, ws = false;
  bool plain() const { return !fusion && !recorder && !ws; }
  std::string suffix() const {
    std::string s;
    if (fusion) s += " + fusion";
    if (recorder) s += " + recorder";
    if (ws) s += " + ws client";
    return s;
  }
};

double loadavg1() {
  std::ifstream in("/proc/loadavg");
  double l = -1;
  in >> l;
  return l;
}

std::string loadavg_line() {
  std::ifstream in("/proc/loadavg");
  std::string s;
  std::getline(in, s);
  return s;
}

int udp_socket(std::uint16_t port, std::uint16_t* bound = nullptr) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(port);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) throw std::runtime_error("bind failed");
  int buf = 4 << 20;
  ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &buf, sizeof buf);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  if (bound) *bound = ntohs(a.sin_port);
  return fd;
}

std::vector<std::uint16_t> free_udp_ports(int n) {
  std::vector<int> probes;
  std::vector<std::uint16_t> ports;
  for (int i = 0; i < n; ++i) {
    std::uint16_t p;
    probes.push_back(udp_socket(0, &p));
    ports.push_back(p);
  }
  for (int fd : probes) ::close(fd);
  return ports;
}

std::uint16_t free_tcp_port() { return static_cast<std::uint16_t>(testing::free_port(SOCK_STREAM)); }

sockaddr_in loopback(std::uint16_t port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(port);
  return a;
}

// /proc/.../schedstat: on-CPU ns and the number of times scheduled in.
struct Cpu {
  std::int64_t run_ns = 0;
  std::int64_t sched_ins = 0;
  int threads = 0;
  Cpu operator-(const Cpu& o) const { return {run_ns - o.run_ns, sched_ins - o.sched_ins, threads}; }
};

Cpu read_schedstat(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::int64_t run = 0, wait = 0, count = 0;
  Cpu c;
  if (in >> run >> wait >> count) c = {run, count, 1};
  return c;
}

// Every thread of `pid` (threads that ended since the first reading drop out; the hub's
// threads live as long as the hub).
Cpu process_cpu(pid_t pid) {
  Cpu total;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec)) {
    const Cpu c = read_schedstat(e.path() / "schedstat");
    total.run_ns += c.run_ns;
    total.sched_ins += c.sched_ins;
    total.threads += c.threads;
  }
  return total;
}

struct Samples {
  std::vector<double> us;
  double pct(double q) const {
    if (us.empty()) return NAN;
    auto v = us;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5))];
  }
};

// The body every tracker sends: a realistic walking person (so fusion associates and fuses
// it as it would a real one), hips moved to x = z = 0; each datagram shifts it by
// (tick * kStepPerFrame, 0, body * kBodySpacing).
core::Skeleton base_body() {
  core::Skeleton s = bench::walking_person();
  const Eigen::Vector3f hips = s.joints[0].position;
  for (auto& j : s.joints) {
    j.position.x() -= hips.x();
    j.position.z() -= hips.z();
    j.confidence = core::Confidence::High;
  }
  return s;
}

// The cheap well-formedness check of the relay: size, bundle header and address.
bool looks_like_skeleton(const char* p, std::size_t n) {
  static constexpr char kBundle[8] = {'#', 'b', 'u', 'n', 'd', 'l', 'e', '\0'};
  return n == net::mmh::kDatagramSize && std::memcmp(p, kBundle, 8) == 0 &&
         std::memcmp(p + 20, net::mmh::kAddress, sizeof net::mmh::kAddress - 1) == 0;
}

// The malformed datagrams of the flood (fixed seed): none passes the relay's check and
// every one fails the MMH decoder.
std::vector<std::string> malformed_pool(const char* valid, std::size_t size) {
  std::mt19937 rng(11);
  std::vector<std::string> pool;
  for (int i = 0; i < 80; ++i) {
    const int kind = i % 20 < 8 ? 0 : i % 20 < 14 ? 1 : i % 20 < 17 ? 2 : 3;
    std::string d;
    if (kind == 0) {  // a skeleton cut short anywhere
      d.assign(valid, std::uniform_int_distribution<std::size_t>(1, size - 1)(rng));
    } else if (kind == 1) {  // random bytes
      d.resize(std::uniform_int_distribution<std::size_t>(1, size)(rng));
      for (auto& c : d) c = static_cast<char>(rng());
      if (d[0] == '#' || d[0] == '/') d[0] = 'x';
    } else if (kind == 2) {  // a whole skeleton at a wrong address
      d.assign(valid, size);
      d[20 + 11] = 'X';  // "/mh/skeletoX/"
    } else {  // a skeleton with bytes beyond it
      d.assign(valid, size);
      d.append(std::uniform_int_distribution<std::size_t>(1, 600)(rng) * 4, '\0');
    }
    if (looks_like_skeleton(d.data(), d.size())) throw std::logic_error("malformed pool entry passes the relay check");
    net::mmh::Decoded x;
    if (net::mmh::decode_into(d.data(), d.size(), net::mmh::QuaternionLayout::Seed, x).ok())
      throw std::logic_error("malformed pool entry decodes");
    pool.push_back(std::move(d));
  }
  return pool;
}

// What the receiving side needs of a returned MMH datagram, read at the fixed offsets of
// the 896-byte layout (cheaper than a full decode, so the driver disturbs the measurement
// less; checked against the decoder at start by fast_parse_matches_decoder).
struct Returned {
  std::int32_t wire_id;
  std::int32_t frame_index;
  float hips_x, hips_z;
};

std::uint32_t be32(const char* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return ntohl(v);
}

bool fast_parse(const char* p, std::size_t n, Returned& out) {
  if (!looks_like_skeleton(p, n)) return false;
  constexpr std::size_t args = 20 + 16 + 176;  // header, address, type tags
  const auto f = [&](std::size_t arg) {
    const std::uint32_t u = be32(p + args + 4 * arg);
    float v;
    std::memcpy(&v, &u, 4);
    return v;
  };
  out.wire_id = static_cast<std::int32_t>(be32(p + args));
  out.hips_x = f(1);
  out.hips_z = f(3);
  out.frame_index = static_cast<std::int32_t>(be32(p + args + 4 * 170));
  return true;
}

bool fast_parse_matches_decoder() {
  core::Skeleton s = base_body();
  for (auto& j : s.joints) j.position += Eigen::Vector3f(1.25f, 0.0f, 6.0f);
  alignas(8) char buf[net::mmh::kDatagramSize];
  const auto n = net::mmh::encode(s, 3007, core::Posture::Stand, 4321, net::mmh::QuaternionLayout::Seed, buf, sizeof buf);
  net::mmh::Decoded d;
  Returned r{};
  return net::mmh::decode_into(buf, n, net::mmh::QuaternionLayout::Seed, d).ok() && fast_parse(buf, n, r) &&
         r.wire_id == d.wire_id && r.frame_index == d.frame_index && r.hips_x == d.skeleton.joints[0].position.x() &&
         r.hips_z == d.skeleton.joints[0].position.z();
}

struct DriveResult {
  Samples rt;            // round trip of every tracker's datagrams, us
  Samples rt_first;      // the same, tracker 1's datagrams only
  Samples fused;         // fused skeletons (wire id 2000xxx), from tracker 1's send of that body and tick
  Samples burst;         // this driver's time from the first to the last send of a tick, us
  std::uint64_t expected = 0, received = 0, lost = 0, fused_received = 0, fused_unmatched = 0;
  std::uint64_t malformed_sent = 0;
  std::uint64_t ticks = 0;  // ticks sent
  int bodies = 0;           // skeletons per tracker per tick
  double elapsed_s = 0;
};

// Sends the load to `ports` and measures the round trip of each datagram back to `rx_fd`.
DriveResult drive(const Options& o, const std::vector<std::uint16_t>& ports, int rx_fd, double seconds) {
  constexpr std::size_t kRing = 8192;
  const std::size_t slots = static_cast<std::size_t>(o.trackers * o.skeletons);
  std::vector<std::atomic<std::int64_t>> sent(slots * kRing);
  const int tx = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  std::vector<sockaddr_in> dst;
  for (auto p : ports) dst.push_back(loopback(p));

  const core::Skeleton body = base_body();
  core::Skeleton s = body;
  std::atomic<bool> done{false};
  DriveResult r;
  r.rt.us.reserve(static_cast<std::size_t>(seconds * o.rate * static_cast<double>(slots)) + 16);
  r.rt_first.us.reserve(static_cast<std::size_t>(seconds * o.rate * o.skeletons) + 16);
  const std::int64_t warmup_end = now_ns() + 1'000'000'000;

  std::thread rx([&] {
    alignas(8) char buf[2048];
    Returned d;
    while (!done.load()) {
      pollfd p{rx_fd, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      for (;;) {  // drain what is queued: one poll per burst, a timestamp per datagram
        const auto n = ::recv(rx_fd, buf, sizeof buf, MSG_DONTWAIT);
        if (n < 0) break;
        const std::int64_t t = now_ns();
        if (!fast_parse(buf, static_cast<std::size_t>(n), d)) continue;
        // The hub renumbers skeletons (fresh hub ids after each timeout), so the sender's
        // body index travels in HIPS.z and, for fused skeletons, the tick in HIPS.x.
        const int skel = static_cast<int>(std::lround(d.hips_z / kBodySpacing));
        if (skel < 0 || skel >= o.skeletons) continue;
        if (d.wire_id / 1000 == kFusionId) {
          ++r.fused_received;
          const auto k = static_cast<std::int64_t>(std::lround(d.hips_x / kStepPerFrame));
          const std::int64_t at = k >= 0 ? sent[static_cast<std::size_t>(skel) * kRing + static_cast<std::size_t>(k) % kRing].load() : 0;
          if (at == 0 || t - at <= 0 || t - at > 1'000'000'000) {
            ++r.fused_unmatched;
            continue;
          }
          if (at > warmup_end) r.fused.us.push_back((t - at) / 1000.0);
          continue;
        }
        const int tracker = d.wire_id / 1000 - 1;
        if (tracker < 0 || tracker >= o.trackers) continue;
        const auto slot = static_cast<std::size_t>(tracker * o.skeletons + skel);
        const std::int64_t at = sent[slot * kRing + static_cast<std::size_t>(d.frame_index) % kRing].load();
        ++r.received;
        if (at > warmup_end) {
          r.rt.us.push_back((t - at) / 1000.0);
          if (tracker == 0) r.rt_first.us.push_back((t - at) / 1000.0);
        }
      }
    }
  });

  alignas(8) char buf[net::mmh::kDatagramSize];
  std::vector<std::string> pool;
  if (o.malformed > 0) {
    const auto n = net::mmh::encode(s, 1000, core::Posture::Stand, 0, net::mmh::QuaternionLayout::Seed, buf, sizeof buf);
    pool = malformed_pool(buf, n);
  }
  std::size_t next_bad = 0;
  timespec next;
  clock_gettime(CLOCK_MONOTONIC, &next);
  const std::int64_t t_start = now_ns();
  const std::int64_t period = static_cast<std::int64_t>(1e9 / o.rate);
  const auto frames = static_cast<std::int32_t>(seconds * o.rate);
  r.burst.us.reserve(static_cast<std::size_t>(frames));
  for (std::int32_t k = 0; k < frames; ++k) {
    const std::int64_t tick0 = now_ns();
    const timespec tick_start = next;
    for (int t = 0; t < o.trackers; ++t) {
      if (o.spread && t > 0) {  // port t sends at t/T of the period
        timespec at = tick_start;
        at.tv_nsec += period * t / o.trackers;
        while (at.tv_nsec >= 1'000'000'000) {
          at.tv_nsec -= 1'000'000'000;
          ++at.tv_sec;
        }
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, nullptr);
      }
      const auto* to = reinterpret_cast<const sockaddr*>(&dst[static_cast<std::size_t>(t)]);
      for (int sk = 0; sk < o.skeletons; ++sk) {
        const Eigen::Vector3f shift(kStepPerFrame * static_cast<float>(k), 0.0f, kBodySpacing * static_cast<float>(sk));
        for (std::size_t j = 0; j < core::kJointCount; ++j) s.joints[j].position = body.joints[j].position + shift;
        const auto n = net::mmh::encode(s, (t + 1) * 1000 + sk, core::Posture::Stand, k, net::mmh::QuaternionLayout::Seed,
                                        buf, sizeof buf);
        sent[static_cast<std::size_t>(t * o.skeletons + sk) * kRing + static_cast<std::size_t>(k) % kRing] = now_ns();
        ::sendto(tx, buf, n, 0, to, sizeof(sockaddr_in));
        ++r.expected;
        for (int m = 0; m < o.malformed; ++m) {
          const std::string& bad = pool[next_bad++ % pool.size()];
          ::sendto(tx, bad.data(), bad.size(), 0, to, sizeof(sockaddr_in));
          ++r.malformed_sent;
        }
      }
    }
    r.burst.us.push_back((now_ns() - tick0) / 1000.0);
    next.tv_nsec += period;
    while (next.tv_nsec >= 1'000'000'000) {
      next.tv_nsec -= 1'000'000'000;
      ++next.tv_sec;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
  }
  r.elapsed_s = (now_ns() - t_start) * 1e-9;
  r.ticks = static_cast<std::uint64_t>(frames);
  r.bodies = o.skeletons;
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // let the last ones arrive
  done = true;
  rx.join();
  ::close(tx);
  r.lost = r.expected > r.received ? r.expected - r.received : 0;
  return r;
}

// The baseline: a relay process (forked from this driver, so it is scheduled like the hub
// process and not as a thread of the sender) with one thread relaying datagrams from
// `trackers` sockets to `out_port`. Single: recv -> check -> sendto per datagram (the
// issue's "bare relay"). Batched: each ready socket drained with recvmmsg (up to 64), the
// well-formed ones sent with one sendmmsg.
class Relay {
 public:
  Relay(int trackers, std::uint16_t out_port, bool batched) : out_(loopback(out_port)), batched_(batched) {
    ep_ = ::epoll_create1(EPOLL_CLOEXEC);
    for (int i = 0; i < trackers; ++i) {
      std::uint16_t p;
      const int fd = udp_socket(0, &p);
      fds_.push_back(fd);
      ports_.push_back(p);
      add(fd);
    }
    tx_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (::pipe2(stop_pipe_, O_CLOEXEC) != 0 || ::pipe2(result_pipe_, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
    add(stop_pipe_[0]);
    // Everything the child uses is allocated here: this process has no other thread now.
    bufs_.resize(kBatch * kBuf);
    rx_iov_.resize(kBatch);
    tx_iov_.resize(kBatch);
    rx_.resize(kBatch);
    tx_msgs_.resize(kBatch);
    std::fflush(stdout);
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      if (batched_) run_batched();
      else run_single();
      const std::uint64_t counts[2] = {forwarded_, dropped_};
      [[maybe_unused]] const auto w = ::write(result_pipe_[1], counts, sizeof counts);
      ::_exit(0);
    }
    for (int fd : fds_) ::close(fd);
    ::close(tx_);
    ::close(ep_);
    ::close(stop_pipe_[0]);
    ::close(result_pipe_[1]);
  }
  ~Relay() { stop(); }
  const std::vector<std::uint16_t>& ports() const { return ports_; }
  Cpu cpu() const { return process_cpu(pid_); }
  // Ends the relay process; its counters are valid after this.
  void stop() {
    if (pid_ <= 0) return;
    const char c = 'x';
    [[maybe_unused]] const auto w = ::write(stop_pipe_[1], &c, 1);
    std::uint64_t counts[2] = {0, 0};
    if (::read(result_pipe_[0], counts, sizeof counts) == sizeof counts) {
      forwarded_ = counts[0];
      dropped_ = counts[1];
    }
    int st;
    ::waitpid(pid_, &st, 0);
    ::close(stop_pipe_[1]);
    ::close(result_pipe_[0]);
    pid_ = -1;
  }
  std::uint64_t dropped() const { return dropped_; }

 private:
  static constexpr unsigned kBatch = 64;
  static constexpr std::size_t kBuf = 2048;

  void add(int fd) {
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.fd = fd;
    ::epoll_ctl(ep_, EPOLL_CTL_ADD, fd, &ev);
  }

  void run_single() {
    epoll_event evs[64];
    char* buf = bufs_.data();
    for (;;) {
      const int n = ::epoll_wait(ep_, evs, 64, -1);
      for (int i = 0; i < n; ++i) {
        if (evs[i].data.fd == stop_pipe_[0]) return;
        for (;;) {  // drain the socket: recv -> check -> sendto per datagram
          const auto len = ::recv(evs[i].data.fd, buf, kBuf, MSG_DONTWAIT);
          if (len < 0) break;
          if (looks_like_skeleton(buf, static_cast<std::size_t>(len))) {
            ::sendto(tx_, buf, static_cast<std::size_t>(len), 0, reinterpret_cast<sockaddr*>(&out_), sizeof out_);
            ++forwarded_;
          } else {
            ++dropped_;
          }
        }
      }
    }
  }

  void run_batched() {
    for (unsigned i = 0; i < kBatch; ++i) {
      rx_iov_[i] = {bufs_.data() + i * kBuf, kBuf};
      rx_[i].msg_hdr = {};
      rx_[i].msg_hdr.msg_iov = &rx_iov_[i];
      rx_[i].msg_hdr.msg_iovlen = 1;
    }
    epoll_event evs[64];
    for (;;) {
      const int n = ::epoll_wait(ep_, evs, 64, -1);
      for (int i = 0; i < n; ++i) {
        if (evs[i].data.fd == stop_pipe_[0]) return;
        for (;;) {
          const int got = ::recvmmsg(evs[i].data.fd, rx_.data(), kBatch, MSG_DONTWAIT, nullptr);
          if (got <= 0) break;
          unsigned out = 0;
          for (int k = 0; k < got; ++k) {
            const auto idx = static_cast<std::size_t>(k);
            char* p = bufs_.data() + idx * kBuf;
            if (!looks_like_skeleton(p, rx_[idx].msg_len)) {
              ++dropped_;
              continue;
            }
            tx_iov_[out] = {p, rx_[idx].msg_len};
            tx_msgs_[out].msg_hdr = {};
            tx_msgs_[out].msg_hdr.msg_iov = &tx_iov_[out];
            tx_msgs_[out].msg_hdr.msg_iovlen = 1;
            tx_msgs_[out].msg_hdr.msg_name = &out_;
            tx_msgs_[out].msg_hdr.msg_namelen = sizeof out_;
            ++out;
          }
          for (unsigned sent = 0; sent < out;) {
            const int r = ::sendmmsg(tx_, tx_msgs_.data() + sent, out - sent, 0);
            if (r <= 0) break;
            sent += static_cast<unsigned>(r);
          }
          forwarded_ += out;
          if (static_cast<unsigned>(got) < kBatch) break;  // the socket is empty
        }
      }
    }
  }

  sockaddr_in out_;
  bool batched_;
  int ep_ = -1, tx_ = -1;
  int stop_pipe_[2] = {-1, -1}, result_pipe_[2] = {-1, -1};
  pid_t pid_ = -1;
  std::vector<int> fds_;
  std::vector<std::uint16_t> ports_;
  std::vector<char> bufs_;
  std::vector<iovec> rx_iov_, tx_iov_;
  std::vector<mmsghdr> rx_, tx_msgs_;
  std::uint64_t forwarded_ = 0, dropped_ = 0;
};

// One WebSocket client of the control server's live feed, on its own thread.
class WsClient {
 public:
  WsClient(std::uint16_t port, double rate) {
    thread_ = std::thread([this, port, rate] { run(port, rate); });
  }
  ~WsClient() { stop(); }
  // Waits until the server's "hello" arrived (or the client failed).
  bool wait_hello(std::chrono::milliseconds timeout) {
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end && !hello_.load() && !failed_.load()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    return hello_.load();
  }
  std::uint64_t frames() const { return frames_.load(); }
  std::uint64_t messages() const { return messages_.load(); }
  std::uint64_t bytes() const { return bytes_.load(); }
  std::string error() const {
    std::lock_guard l(m_);
    return error_;
  }
  void stop() {
    stop_ = true;
    if (const int fd = fd_.exchange(-1); fd >= 0) ::shutdown(fd, SHUT_RDWR);  // ends the blocking read
    if (thread_.joinable()) thread_.join();
  }

 private:
  void run(std::uint16_t port, double rate) {
    namespace beast = boost::beast;
    namespace websocket = beast::websocket;
    using tcp = boost::asio::ip::tcp;
    try {
      boost::asio::io_context ioc;
      websocket::stream<tcp::socket> ws(ioc);
      const tcp::endpoint ep(boost::asio::ip::make_address("127.0.0.1"), port);
      for (int attempt = 0;; ++attempt) {  // the server binds shortly after the hub starts
        beast::error_code ec;
        ws.next_layer().connect(ep, ec);
        if (!ec) break;
        ws.next_layer().close(ec);
        if (attempt > 500 || stop_) throw std::runtime_error("cannot connect to the control server: " + ec.message());
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      fd_ = ws.next_layer().native_handle();
      char target[64];
      std::snprintf(target, sizeof target, "/ws?rate=%g", rate);
      ws.handshake("127.0.0.1:" + std::to_string(port), target);
      ws.write(boost::asio::buffer(nlohmann::json{{"type", "subscribe"}, {"rate", rate}, {"frames", true}, {"logs", true}}.dump()));
      beast::flat_buffer b;
      while (!stop_) {
        b.clear();
        ws.read(b);
        const auto text = beast::buffers_to_string(b.data());
        ++messages_;
        bytes_ += text.size();
        if (text.find("\"type\":\"hello\"") != std::string::npos) hello_ = true;
        if (text.find("\"type\":\"frames\"") != std::string::npos) ++frames_;
      }
    } catch (const std::exception& e) {
      if (!stop_) {
        std::lock_guard l(m_);
        error_ = e.what();
      }
      failed_ = true;
    }
  }
  std::atomic<bool> stop_{false}, hello_{false}, failed_{false};
  std::atomic<int> fd_{-1};
  std::atomic<std::uint64_t> frames_{0}, messages_{0}, bytes_{0};
  mutable std::mutex m_;
  std::string error_;
  std::thread thread_;
};

// One measured configuration of one run.
struct Result {
  DriveResult d;
  double in_p50 = NAN, in_p99 = NAN, in_p999 = NAN;  // hub-internal histogram, us
  std::uint64_t in_count = 0;
  double idle_cpu = NAN, load_cpu = 0;  // % of one core
  double sched_ins_per_s = 0;           // under the load
  std::uint64_t malformed = 0, tracker_dropped = 0, relay_dropped = 0;
  double stop_ms = NAN;
  double load_avg = 0;
  bool relay = false;
  int threads = 0;
  // variants
  std::uint64_t rec_written = 0, rec_dropped = 0;
  bool rec = false;
  double ws_frames_per_s = NAN;
  std::string note;
};

void wait_for_log(testing::HubProcess& hub, const std::string& needle, std::chrono::seconds timeout) {
  const auto end = Clock::now() + timeout;
  while (Clock::now() < end) {
    if (hub.log().find(needle) != std::string::npos) return;
    if (!hub.running()) throw std::runtime_error("hub exited before '" + needle + "':\n" + hub.log());
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  throw std::runtime_error("hub did not log '" + needle + "':\n" + hub.log());
}

// A --hub given as "io:PATH" is PATH run with [hub] network_thread = "io" (the network
// loop on one I/O thread instead of the hub thread), so both can be measured in one run.
constexpr std::string_view kIoPrefix = "io:";
bool io_variant(const std::string& hub) { return hub.rfind(kIoPrefix, 0) == 0; }
std::string hub_binary(const std::string& hub) { return io_variant(hub) ? hub.substr(kIoPrefix.size()) : hub; }

std::string hub_config(int trackers, const std::vector<std::uint16_t>& ports, std::uint16_t rx_port, const Variant& v,
                       const std::filesystem::path& dir, bool io = false) {
  std::string cfg = io ? "[hub]\nnetwork_thread = \"io\"\n" : "";
  cfg += "[[output]]\ntype = \"mmh-osc\"\nhost = \"127.0.0.1\"\nport = " + std::to_string(rx_port) +
                    "\nquaternion_layout = \"xyzw\"\n";
  if (v.recorder)
    cfg += "[[output]]\ntype = \"recorder\"\nfolder = \"" + (dir / "takes").string() +
           "\"\nautostart = true\nosc_port = 0\n";
  for (int i = 0; i < trackers; ++i)
    cfg += "[[tracker]]\nid = " + std::to_string(i + 1) + "\ntype = \"mmh-osc\"\nhost = \"127.0.0.1\"\nport = " +
           std::to_string(ports[static_cast<std::size_t>(i)]) + "\nquaternion_layout = \"xyzw\"\n";
  if (v.fusion) cfg += "[[fusion]]\nid = " + std::to_string(kFusionId) + "\nmembers = [1, 2]\nrate = 0\n";
  return cfg;
}

// Starts `binary` with T mmh-osc trackers and an mmh-osc output to `rx_port` (plus the
// variant's parts), waits for it to stream, measures idle CPU then the load. Throws with
// the hub's log on failure.
Result measure_hub(const Options& o, const std::string& binary, const Variant& v, int rx_fd, std::uint16_t rx_port) {
  const auto ports = free_udp_ports(o.trackers);
  testing::TempDir dir("mh_bench");
  const auto config = dir.write("bench.toml", hub_config(o.trackers, ports, rx_port, v, dir.path(), io_variant(binary)));
  const auto status_path = dir.path() / "status.json";
  const std::uint16_t http_port = v.ws ? free_tcp_port() : 0;
  const std::string http = v.ws ? "127.0.0.1:" + std::to_string(http_port) : "off";
  testing::HubProcess hub(hub_binary(binary), {"run", config.string(), "--quiet", "--http", http, "--log-level", "warn", "--status-json", status_path.string()},
                          dir.path() / "hub.log");
  // Wait for the hub to listen (a short probe run), then let skeletons time out.
  for (int attempt = 0;; ++attempt) {
    Options probe = o;
    probe.rate = 20;
    probe.malformed = 0;
    const auto s = drive(probe, ports, rx_fd, 0.5);
    if (s.lost < static_cast<std::uint64_t>(0.5 * 20 * o.trackers * o.skeletons)) break;
    if (attempt > 20 || !hub.running()) throw std::runtime_error("hub did not come up:\n" + hub.log());
  }
  std::optional<WsClient> ws;
  if (v.ws) {
    ws.emplace(http_port, o.ws_rate);
    if (!ws->wait_hello(std::chrono::seconds(5)))
      throw std::runtime_error("WebSocket client got no hello: " + ws->error() + "\n" + hub.log());
  }
  std::this_thread::sleep_for(std::chrono::seconds(1));

  Result r;
  r.load_avg = loadavg1();
  const double idle_s = 3.0;
  const Cpu idle0 = process_cpu(hub.pid());
  const std::int64_t t_idle0 = now_ns();
  std::this_thread::sleep_for(std::chrono::duration<double>(idle_s));
  r.idle_cpu = 100.0 * (process_cpu(hub.pid()) - idle0).run_ns / static_cast<double>(now_ns() - t_idle0);

  const std::uint64_t ws_frames0 = ws ? ws->frames() : 0;
  const Cpu cpu0 = process_cpu(hub.pid());
  const std::int64_t t0 = now_ns();
  r.d = drive(o, ports, rx_fd, o.seconds);
  const Cpu cpu = process_cpu(hub.pid()) - cpu0;
  const double window_s = (now_ns() - t0) * 1e-9;
  r.load_cpu = 100.0 * cpu.run_ns / (window_s * 1e9);
  r.sched_ins_per_s = cpu.sched_ins / window_s;
  r.threads = cpu.threads;
  if (ws) {
    r.ws_frames_per_s = (ws->frames() - ws_frames0) / window_s;
    if (!ws->error().empty()) r.note += "ws client: " + ws->error() + "; ";
  }
  const std::int64_t stop0 = now_ns();
  const int code = hub.stop(SIGTERM, std::chrono::seconds(30));
  r.stop_ms = (now_ns() - stop0) * 1e-6;
  if (code != 0) r.note += "hub exit code " + std::to_string(code) + "; ";
  if (ws) ws->stop();
  nlohmann::json status;
  try {
    status = nlohmann::json::parse(testing::read_file(status_path));
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("no status from the hub: ") + e.what() + "\n" + hub.log());
  }
  const auto& out_lat = status["outputs"][0]["status"]["latency_us"];
  r.in_count = out_lat["count"].get<std::uint64_t>();
  r.in_p50 = out_lat["p50"].get<double>();
  r.in_p99 = out_lat["p99"].get<double>();
  r.in_p999 = out_lat["p999"].get<double>();
  for (const auto& t : status["trackers"]) {
    r.malformed += t.value("malformed", std::uint64_t{0});
    r.tracker_dropped += t.value("dropped", std::uint64_t{0});
  }
  for (const auto& out : status["outputs"])
    if (out.value("type", "") == "recorder") {
      r.rec = true;
      r.rec_written = out["status"].value("frames_written", std::uint64_t{0});
      r.rec_dropped = out["status"].value("frames_dropped", std::uint64_t{0});
      if (out["status"].value("failed", false)) r.note += "recorder failed: " + out["status"].value("last_error", "") + "; ";
    }
  return r;
}

Result measure_relay(const Options& o, int rx_fd, std::uint16_t rx_port, bool batched) {
  Result r;
  r.load_avg = loadavg1();
  Relay relay(o.trackers, rx_port, batched);
  const Cpu cpu0 = relay.cpu();
  const std::int64_t t0 = now_ns();
  r.d = drive(o, relay.ports(), rx_fd, o.seconds);
  const Cpu cpu = relay.cpu() - cpu0;
  relay.stop();
  const double window_s = (now_ns() - t0) * 1e-9;
  r.load_cpu = 100.0 * cpu.run_ns / (window_s * 1e9);
  r.sched_ins_per_s = cpu.sched_ins / window_s;
  r.threads = 1;
  r.relay = true;
  r.relay_dropped = relay.dropped();
  return r;
}

double median(std::vector<double> v) {
  std::erase_if(v, [](double x) { return std::isnan(x); });
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

using Figures = std::map<std::string, double>;

// The figures of configuration `c` in one run, with ratios to that run's relay (index 0)
// and batched relay (index `batched`, 0 if none), and differences to the plain run of the
// same binary (index `plain`).
Figures figures(const std::vector<Result>& run, std::size_t c, std::size_t plain, std::size_t batched) {
  const Result& x = run[c];
  const Result& relay = run[0];
  Figures f;
  f["p50"] = x.d.rt.pct(0.5);
  f["p99"] = x.d.rt.pct(0.99);
  f["p999"] = x.d.rt.pct(0.999);
  f["lost"] = static_cast<double>(x.d.lost);
  f["sent"] = static_cast<double>(x.d.expected);
  f["cpu"] = x.load_cpu;
  const double datagrams_per_s = x.d.expected / std::max(x.d.elapsed_s, 1e-9);
  f["sched_per_dgram"] = x.sched_ins_per_s / std::max(datagrams_per_s, 1e-9);
  f["load"] = x.load_avg;
  f["malformed_sent"] = static_cast<double>(x.d.malformed_sent);
  f["burst"] = x.d.burst.pct(0.5);
  if (c != 0) {
    f["r50"] = f["p50"] / relay.d.rt.pct(0.5);
    f["r999"] = f["p999"] / relay.d.rt.pct(0.999);
    f["rcpu"] = x.load_cpu / relay.load_cpu;
  }
  if (x.relay) {
    f["relay_dropped"] = static_cast<double>(x.relay_dropped);
    return f;
  }
  if (batched) {
    const Result& b = run[batched];
    f["b50"] = f["p50"] / b.d.rt.pct(0.5);
    f["b999"] = f["p999"] / b.d.rt.pct(0.999);
    f["bcpu"] = x.load_cpu / b.load_cpu;
  }
  f["i50"] = x.in_p50;
  f["i99"] = x.in_p99;
  f["i999"] = x.in_p999;
  f["idle"] = x.idle_cpu;
  f["stop"] = x.stop_ms;
  f["malformed"] = static_cast<double>(x.malformed);
  f["tracker_dropped"] = static_cast<double>(x.tracker_dropped);
  if (c != plain) f["d50"] = f["p50"] - run[plain].d.rt.pct(0.5);
  if (x.d.fused_received > 0 || !x.d.fused.us.empty()) {
    f["fused_p50"] = x.d.fused.pct(0.5);
    f["fused_p999"] = x.d.fused.pct(0.999);
    f["fused_added"] = x.d.fused.pct(0.5) - x.d.rt_first.pct(0.5);
    f["first_p50"] = x.d.rt_first.pct(0.5);
    f["fused_per_tick"] = static_cast<double>(x.d.fused_received) / std::max<double>(static_cast<double>(x.d.ticks) * x.d.bodies, 1);
    f["fused_unmatched"] = static_cast<double>(x.d.fused_unmatched);
  }
  if (x.rec) {
    f["rec_written"] = static_cast<double>(x.rec_written);
    f["rec_dropped"] = static_cast<double>(x.rec_dropped);
  }
  if (!std::isnan(x.ws_frames_per_s)) f["ws_fps"] = x.ws_frames_per_s;
  return f;
}

std::string cell(const Figures& f, const std::string& k, const char* fmt) {
  auto it = f.find(k);
  if (it == f.end() || std::isnan(it->second)) return "";
  char b[64];
  std::snprintf(b, sizeof b, fmt, it->second);
  return b;
}

void print_table(const std::vector<std::string>& names, const std::vector<Figures>& rows, bool with_load) {
  std::printf("| configuration | RT p50 us | RT p99 us | RT p99.9 us | lost | p50 / relay | p99.9 / relay | internal p50 us | "
              "internal p99 us | internal p99.9 us | CPU %% of a core | CPU / relay | sched-ins per datagram | idle CPU %% | "
              "p50 - plain us | stop ms | send burst p50 us |%s\n",
              with_load ? " load avg |" : "");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|%s\n", with_load ? "---|" : "");
  for (std::size_t c = 0; c < rows.size(); ++c) {
    const Figures& f = rows[c];
    std::printf("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |", names[c].c_str(),
                cell(f, "p50", "%.1f").c_str(), cell(f, "p99", "%.1f").c_str(), cell(f, "p999", "%.1f").c_str(),
                cell(f, "lost", "%.0f").c_str(), c == 0 ? "1.00" : cell(f, "r50", "%.2f").c_str(),
                c == 0 ? "1.00" : cell(f, "r999", "%.2f").c_str(), cell(f, "i50", "%.1f").c_str(),
                cell(f, "i99", "%.1f").c_str(), cell(f, "i999", "%.1f").c_str(), cell(f, "cpu", "%.2f").c_str(),
                c == 0 ? "1.00" : cell(f, "rcpu", "%.2f").c_str(), cell(f, "sched_per_dgram", "%.2f").c_str(),
                cell(f, "idle", "%.2f").c_str(), cell(f, "d50", "%+.1f").c_str(), cell(f, "stop", "%.0f").c_str(),
                cell(f, "burst", "%.0f").c_str());
    if (with_load) std::printf(" %s |", cell(f, "load", "%.2f").c_str());
    std::printf("\n");
  }
  // What the columns cannot hold: malformed, fusion, recorder, WebSocket.
  std::printf("\n");
  for (std::size_t c = 0; c < rows.size(); ++c) {
    const Figures& f = rows[c];
    if (f.count("malformed_sent") && f.at("malformed_sent") > 0) {
      if (f.count("relay_dropped"))
        std::printf("- %s: malformed sent %s, dropped by its check %s\n", names[c].c_str(), cell(f, "malformed_sent", "%.0f").c_str(),
                    cell(f, "relay_dropped", "%.0f").c_str());
      else
        std::printf("- %s: malformed sent %s, counted by the hub (status `malformed`) %s\n", names[c].c_str(),
                    cell(f, "malformed_sent", "%.0f").c_str(), cell(f, "malformed", "%.0f").c_str());
    }
    if (f.count("b50"))
      std::printf("- %s against the batched relay: p50 %s, p99.9 %s, CPU %s\n", names[c].c_str(), cell(f, "b50", "%.2f").c_str(),
                  cell(f, "b999", "%.2f").c_str(), cell(f, "bcpu", "%.2f").c_str());
    if (f.count("tracker_dropped") && f.at("tracker_dropped") > 0)
      std::printf("- %s: frames dropped by trackers (ring full) %s\n", names[c].c_str(), cell(f, "tracker_dropped", "%.0f").c_str());
    if (f.count("fused_p50"))
      std::printf("- %s: fused skeletons RT p50 %s us, p99.9 %s us (from tracker 1's send of that body and tick); tracker 1's "
                  "raw RT p50 %s us; **added per fused skeleton %s us**; fused datagrams per body per tick %s; unmatched %s\n",
                  names[c].c_str(), cell(f, "fused_p50", "%.1f").c_str(), cell(f, "fused_p999", "%.1f").c_str(),
                  cell(f, "first_p50", "%.1f").c_str(), cell(f, "fused_added", "%+.1f").c_str(),
                  cell(f, "fused_per_tick", "%.2f").c_str(), cell(f, "fused_unmatched", "%.0f").c_str());
    if (f.count("rec_written"))
      std::printf("- %s: recorder frames written %s, dropped %s\n", names[c].c_str(), cell(f, "rec_written", "%.0f").c_str(),
                  cell(f, "rec_dropped", "%.0f").c_str());
    if (f.count("ws_fps"))
      std::printf("- %s: WebSocket frames messages received %s /s\n", names[c].c_str(), cell(f, "ws_fps", "%.1f").c_str());
  }
}

std::vector<std::string> hub_names(const Options& o) {
  std::vector<std::string> n;
  for (std::size_t i = 0; i < o.hubs.size(); ++i) n.push_back(o.hubs.size() == 1 ? std::string("motionhub") : "hub " + std::to_string(i + 1));
  return n;
}

// --idle-trackers: CPU of a hub with N idle mmh-osc trackers, and its stop time.
int run_idle(const Options& o) {
  const auto names = hub_names(o);
  std::printf("idle: %d mmh-osc trackers, nothing sending, one mmh-osc output, --http off; CPU over %.0f s after "
              "'running' + 1 s; %d run(s)\n\n",
              o.idle_trackers, o.seconds, o.runs);
  std::map<std::size_t, std::map<std::string, std::vector<double>>> m;
  std::printf("| run | configuration | CPU %% of a core | sched-ins/s | threads | stop ms | load avg |\n|---|---|---|---|---|---|---|\n");
  for (int run = 0; run < o.runs; ++run) {
    for (std::size_t h = 0; h < o.hubs.size(); ++h) {
      const auto ports = free_udp_ports(o.idle_trackers + 1);
      testing::TempDir dir("mh_bench_idle");
      const auto config = dir.write(
          "idle.toml", hub_config(o.idle_trackers, std::vector<std::uint16_t>(ports.begin() + 1, ports.end()), ports[0],
                                  Variant{}, dir.path(), io_variant(o.hubs[h])));
      testing::HubProcess hub(hub_binary(o.hubs[h]), {"run", config.string(), "--quiet", "--http", "off"}, dir.path() / "hub.log");
      try {
        wait_for_log(hub, "] running ", std::chrono::seconds(30));
      } catch (const std::exception& e) {
        std::cerr << e.what() << "\n";
        return 1;
      }
      std::this_thread::sleep_for(std::chrono::seconds(1));
      const double load = loadavg1();
      const Cpu c0 = process_cpu(hub.pid());
      const std::int64_t t0 = now_ns();
      std::this_thread::sleep_for(std::chrono::duration<double>(o.seconds));
      const Cpu c = process_cpu(hub.pid()) - c0;
      const double window_s = (now_ns() - t0) * 1e-9;
      const std::int64_t s0 = now_ns();
      const int code = hub.stop(SIGTERM, std::chrono::seconds(60));
      const double stop_ms = (now_ns() - s0) * 1e-6;
      const double cpu = 100.0 * c.run_ns / (window_s * 1e9);
      m[h]["cpu"].push_back(cpu);
      m[h]["sched"].push_back(c.sched_ins / window_s);
      m[h]["stop"].push_back(stop_ms);
      m[h]["load"].push_back(load);
      std::printf("| %d | %s | %.3f | %.0f | %d | %.0f%s | %.2f |\n", run + 1, names[h].c_str(), cpu, c.sched_ins / window_s,
                  c.threads, stop_ms, code == 0 ? "" : (" (exit " + std::to_string(code) + ")").c_str(), load);
      std::fflush(stdout);
    }
  }
  std::printf("\nmedian over %d run(s)\n\n| configuration | idle trackers | CPU %% of a core | sched-ins/s | stop ms (SIGTERM to exit) | load avg |\n|---|---|---|---|---|---|\n", o.runs);
  for (std::size_t h = 0; h < o.hubs.size(); ++h) {
    auto& x = m[h];
    std::printf("| %s | %d | %.3f | %.0f | %.0f | %.2f-%.2f |\n", names[h].c_str(), o.idle_trackers, median(x["cpu"]),
                median(x["sched"]), median(x["stop"]), *std::min_element(x["load"].begin(), x["load"].end()),
                *std::max_element(x["load"].begin(), x["load"].end()));
  }
  return 0;
}

const char* kUsage =
    "usage: bench_hub_latency [--shape 1-5] [--seconds N] [--trackers N] [--skeletons N] [--rate HZ] [--malformed N]\n"
    "                         [--runs N] [--hub [io:]PATH]... [--fusion] [--recorder] [--ws-client] [--ws-rate HZ]\n"
    "                         [--batch-relay] [--spread] [--idle-trackers N]\n";

}  // namespace

int main(int argc, char** argv) {
  Options o;
  std::optional<int> trackers, skeletons, malformed;
  std::optional<double> rate;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&]() -> double {
      if (i + 1 >= argc) {
        std::cerr << k << " needs a value\n" << kUsage;
        std::exit(2);
      }
      return std::atof(argv[++i]);
    };
    if (k == "--seconds") o.seconds = value();
    else if (k == "--trackers") trackers = static_cast<int>(value());
    else if (k == "--skeletons") skeletons = static_cast<int>(value());
    else if (k == "--rate") rate = value();
    else if (k == "--malformed") malformed = static_cast<int>(value());
    else if (k == "--runs") o.runs = std::max(1, static_cast<int>(value()));
    else if (k == "--shape") o.shape = static_cast<int>(value());
    else if (k == "--ws-rate") o.ws_rate = value();
    else if (k == "--idle-trackers") o.idle_trackers = static_cast<int>(value());
    else if (k == "--hub") {
      value();
      o.hubs.push_back(argv[i]);
    } else if (k == "--fusion") o.fusion = true;
    else if (k == "--recorder") o.recorder = true;
    else if (k == "--ws-client") o.ws_client = true;
    else if (k == "--batch-relay") o.batch_relay = true;
    else if (k == "--spread") o.spread = true;
    else {
      std::cerr << kUsage;
      return 2;
    }
  }
  switch (o.shape) {
    case 0: break;
    case 1: o.trackers = 1, o.skeletons = 8, o.rate = 120; break;
    case 2: o.trackers = 4, o.skeletons = 2, o.rate = 120; break;
    case 3: o.trackers = 16, o.skeletons = 4, o.rate = 120; break;
    case 4: o.trackers = 100, o.skeletons = 1, o.rate = 120; break;
    case 5: o.trackers = 1, o.skeletons = 8, o.rate = 120, o.malformed = 10; break;
    default: std::cerr << "--shape is 1-5\n" << kUsage; return 2;
  }
  if (trackers) o.trackers = *trackers;
  if (skeletons) o.skeletons = *skeletons;
  if (rate) o.rate = *rate;
  if (malformed) o.malformed = *malformed;
  if (o.trackers < 1 || o.trackers > 999 || o.skeletons < 1 || o.skeletons > 16 || o.rate <= 0 || o.malformed < 0) {
    std::cerr << "need 1-999 trackers, 1-16 skeletons, a positive rate and malformed >= 0\n";
    return 2;
  }
  if (o.fusion && o.trackers < 2) {
    std::cerr << "--fusion fuses trackers 1 and 2: it needs at least 2 trackers (shapes 2-4, or --trackers 2+)\n";
    return 2;
  }
  if (o.hubs.empty()) o.hubs.push_back(MH_BINARY);
  if (!fast_parse_matches_decoder()) {
    std::cerr << "internal error: the fixed-offset MMH reader disagrees with the decoder\n";
    return 1;
  }

  std::string command;
  for (int i = 0; i < argc; ++i) command += (i ? " " : "") + std::string(argv[i]);
  std::printf("command: `%s`\n\n", command.c_str());
  std::printf("load average at start: %s\n", loadavg_line().c_str());
  const auto hnames = hub_names(o);
  for (std::size_t i = 0; i < o.hubs.size(); ++i) std::printf("%s: %s\n", hnames[i].c_str(), o.hubs[i].c_str());
  if (o.idle_trackers > 0) return run_idle(o);

  std::vector<Variant> variants{Variant{}};
  if (o.fusion) variants.push_back({.fusion = true});
  if (o.recorder) variants.push_back({.recorder = true});
  if (o.ws_client) variants.push_back({.ws = true});
  std::vector<std::string> names{"relay"};
  std::vector<std::size_t> plain_of{0};
  const std::size_t batched = o.batch_relay ? 1 : 0;
  if (o.batch_relay) {
    names.push_back("relay, batched (recvmmsg/sendmmsg)");
    plain_of.push_back(0);
  }
  std::vector<std::pair<std::size_t, Variant>> configs;  // hub index, variant
  for (std::size_t h = 0; h < o.hubs.size(); ++h)
    for (const auto& v : variants) {
      if (v.plain()) plain_of.push_back(names.size());
      else plain_of.push_back(plain_of.back());
      names.push_back(hnames[h] + v.suffix());
      configs.emplace_back(h, v);
    }

  std::uint16_t rx_port;
  const int rx_fd = udp_socket(0, &rx_port);
  const double per_s = o.trackers * o.skeletons * o.rate;
  std::printf("load%s: %d port(s) x %d skeleton(s) x %g Hz = %g datagrams/s in and out", o.shape ? (" (shape " + std::to_string(o.shape) + ")").c_str() : "",
              o.trackers, o.skeletons, o.rate, per_s);
  if (o.malformed) std::printf(", plus %d malformed after each valid one on the same port (%g/s)", o.malformed, per_s * o.malformed);
  std::printf(o.spread ? "; each port sends its skeletons at its own phase of the tick (port i at i/%d of the period)"
                       : "; every port's skeletons sent back to back at the start of each tick", o.trackers);
  std::printf("; %g s per measurement, first 1 s discarded; %d run(s)\n", o.seconds, o.runs);
  std::printf("relay: a separate process, one thread, epoll over the same number of ports, recv -> cheap check -> "
              "sendto per datagram (forwards only well-formed skeletons); ratios are against it\n");
  if (o.batch_relay)
    std::printf("batched relay: the same with recvmmsg (up to 64 per socket) and one sendmmsg per batch\n");

  std::vector<std::vector<Result>> runs;
  for (int run = 0; run < o.runs; ++run) {
    std::vector<Result> results;
    results.push_back(measure_relay(o, rx_fd, rx_port, false));
    if (o.batch_relay) results.push_back(measure_relay(o, rx_fd, rx_port, true));
    for (const auto& [h, v] : configs) {
      try {
        results.push_back(measure_hub(o, o.hubs[h], v, rx_fd, rx_port));
      } catch (const std::exception& e) {
        std::cerr << e.what() << "\n";
        return 1;
      }
    }
    std::printf("\nrun %d of %d (load average after it: %s)\n\n", run + 1, o.runs, loadavg_line().c_str());
    std::vector<Figures> rows;
    for (std::size_t c = 0; c < results.size(); ++c) rows.push_back(figures(results, c, plain_of[c], batched));
    print_table(names, rows, true);
    for (std::size_t c = 1; c < results.size(); ++c)
      if (!results[c].note.empty()) std::printf("- %s: %s\n", names[c].c_str(), results[c].note.c_str());
    std::fflush(stdout);
    runs.push_back(std::move(results));
  }

  if (o.runs > 1) {
    std::printf("\nmedian over %d runs (ratios and differences taken per run against that run's relay / plain hub run)\n\n", o.runs);
    std::vector<Figures> rows;
    double lmin = 1e9, lmax = 0;
    for (std::size_t c = 0; c < names.size(); ++c) {
      std::map<std::string, std::vector<double>> m;
      for (const auto& r : runs) {
        for (const auto& [k, v] : figures(r, c, plain_of[c], batched)) m[k].push_back(v);
        lmin = std::min(lmin, r[c].load_avg);
        lmax = std::max(lmax, r[c].load_avg);
      }
      Figures f;
      for (auto& [k, v] : m) f[k] = median(v);
      rows.push_back(f);
    }
    print_table(names, rows, false);
    std::printf("\nload average (1 min) during the measurements: %.2f-%.2f\n", lmin, lmax);
  }
  ::close(rx_fd);
  return 0;
}
