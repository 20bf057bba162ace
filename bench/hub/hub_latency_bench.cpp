// Hub-added latency and CPU of the real motionhub process, MMH OSC in to MMH OSC out.
//
// Drives `motionhub run` with T mmh-osc trackers (one UDP port each) receiving S
// skeletons per frame at R Hz, its mmh-osc output sending back to this program, and
// measures per datagram: sent here -> received back here (loopback twice plus the hub).
// A baseline in the same run replaces the hub by a minimal forwarder thread (recv ->
// sendto, the same two loopback hops without any processing), so "hub-added" is the
// difference of medians. The hub's own histogram (datagram received -> datagram sent,
// inside the process) comes from its status at exit. CPU: the hub's threads' run time
// from /proc/<pid>/task/*/schedstat over the window, idle and loaded; the forwarder
// thread's own CPU under the same load is the baseline for it (the kernel's loopback
// work for these datagrams is charged to whoever sends them, so it is in both).
//
// Before/after comparisons in one run: `--hub PATH` (repeatable) measures each binary in
// turn after the same baseline, and `--runs N` repeats the whole sequence, printing each
// run and then the median over runs of every figure and of the per-run ratios.
//
// Usage: bench_hub_latency [--seconds 20] [--trackers 4] [--skeletons 2] [--rate 120]
//                          [--runs 1] [--hub PATH]...
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <unistd.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <map>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "net/mmh_protocol.hpp"
#include "support/hub_process.hpp"

namespace {

using namespace mh;
using Clock = std::chrono::steady_clock;

std::int64_t now_ns() { return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count(); }

struct Options {
  double seconds = 20;
  int trackers = 4;
  int skeletons = 2;
  double rate = 120;
  int runs = 1;
  std::vector<std::string> hubs;  // empty: the motionhub built with this driver
};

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

sockaddr_in loopback(std::uint16_t port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(port);
  return a;
}

// Sum of on-CPU time of every thread of `pid`, ns.
std::int64_t process_cpu_ns(pid_t pid) {
  std::int64_t total = 0;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec)) {
    std::ifstream in(e.path() / "schedstat");
    std::int64_t run = 0;
    if (in >> run) total += run;
  }
  return total;
}

struct Samples {
  std::vector<double> us;
  double pct(double q) const {
    if (us.empty()) return 0;
    auto v = us;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5))];
  }
};

// Sends the load to `ports` and measures the round trip of each datagram back to `rx_fd`.
Samples drive(const Options& o, const std::vector<std::uint16_t>& ports, int rx_fd, double seconds,
              std::uint64_t& lost) {
  constexpr std::size_t kRing = 8192;
  const std::size_t slots = static_cast<std::size_t>(o.trackers * o.skeletons);
  std::vector<std::atomic<std::int64_t>> sent(slots * kRing);
  const int tx = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  std::vector<sockaddr_in> dst;
  for (auto p : ports) dst.push_back(loopback(p));

  core::Skeleton s;
  for (auto& j : s.joints) j.confidence = core::Confidence::High;
  std::atomic<bool> done{false};
  std::uint64_t received = 0, expected = 0;
  Samples samples;
  samples.us.reserve(static_cast<std::size_t>(seconds * o.rate * slots) + 16);
  const std::int64_t warmup_end = now_ns() + 1'000'000'000;

  std::thread rx([&] {
    alignas(8) char buf[2048];
    net::mmh::Decoded d;
    while (!done.load()) {
      pollfd p{rx_fd, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      const auto n = ::recv(rx_fd, buf, sizeof buf, 0);
      const std::int64_t t = now_ns();
      if (n <= 0 || !net::mmh::decode_into(buf, static_cast<std::size_t>(n), net::mmh::QuaternionLayout::Seed, d).ok()) continue;
      // The hub renumbers skeletons (fresh hub ids after each timeout), so the sender's
      // skeleton index travels in HIPS.z.
      const int tracker = d.wire_id / 1000 - 1;
      const int skel = static_cast<int>(std::lround(d.skeleton.joints[0].position.z()));
      if (tracker < 0 || tracker >= o.trackers || skel >= o.skeletons) continue;
      const auto slot = static_cast<std::size_t>(tracker * o.skeletons + skel);
      const std::int64_t at = sent[slot * kRing + static_cast<std::size_t>(d.frame_index) % kRing].load();
      ++received;
      if (at > warmup_end) samples.us.push_back((t - at) / 1000.0);
    }
  });

  alignas(8) char buf[net::mmh::kDatagramSize];
  timespec next;
  clock_gettime(CLOCK_MONOTONIC, &next);
  const std::int64_t period = static_cast<std::int64_t>(1e9 / o.rate);
  const auto frames = static_cast<std::int32_t>(seconds * o.rate);
  for (std::int32_t k = 0; k < frames; ++k) {
    for (int t = 0; t < o.trackers; ++t) {
      for (int sk = 0; sk < o.skeletons; ++sk) {
        s.joints[0].position = {0.01f * k, 1.0f, static_cast<float>(sk)};
        const auto n = net::mmh::encode(s, (t + 1) * 1000 + sk, core::Posture::Stand, k, net::mmh::QuaternionLayout::Seed,
                                        buf, sizeof buf);
        sent[static_cast<std::size_t>(t * o.skeletons + sk) * kRing + static_cast<std::size_t>(k) % kRing] = now_ns();
        ::sendto(tx, buf, n, 0, reinterpret_cast<const sockaddr*>(&dst[static_cast<std::size_t>(t)]), sizeof(sockaddr_in));
        ++expected;
      }
    }
    next.tv_nsec += period;
    while (next.tv_nsec >= 1'000'000'000) {
      next.tv_nsec -= 1'000'000'000;
      ++next.tv_sec;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // let the last ones arrive
  done = true;
  rx.join();
  ::close(tx);
  lost = expected > received ? expected - received : 0;
  return samples;
}

// The baseline: a thread forwarding datagrams from `in` sockets to `out_port` untouched.
class Forwarder {
 public:
  Forwarder(int trackers, std::uint16_t out_port) : out_(loopback(out_port)) {
    for (int i = 0; i < trackers; ++i) {
      std::uint16_t p;
      fds_.push_back(udp_socket(0, &p));
      ports_.push_back(p);
    }
    tx_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    thread_ = std::thread([this] {
      tid_ = static_cast<pid_t>(::syscall(SYS_gettid));
      std::vector<pollfd> pf;
      for (int fd : fds_) pf.push_back({fd, POLLIN, 0});
      char buf[2048];
      while (!stop_) {
        if (::poll(pf.data(), pf.size(), 50) <= 0) continue;
        for (auto& p : pf)
          if (p.revents & POLLIN) {
            const auto n = ::recv(p.fd, buf, sizeof buf, MSG_DONTWAIT);
            if (n > 0) ::sendto(tx_, buf, static_cast<std::size_t>(n), 0, reinterpret_cast<sockaddr*>(&out_), sizeof out_);
          }
      }
    });
  }
  ~Forwarder() {
    stop_ = true;
    thread_.join();
    for (int fd : fds_) ::close(fd);
    ::close(tx_);
  }
  const std::vector<std::uint16_t>& ports() const { return ports_; }
  // On-CPU time of the forwarding thread, ns: the CPU floor of the same traffic.
  std::int64_t cpu_ns() const {
    while (tid_.load() == 0) std::this_thread::yield();
    std::ifstream in("/proc/self/task/" + std::to_string(tid_.load()) + "/schedstat");
    std::int64_t run = 0;
    in >> run;
    return run;
  }

 private:
  std::atomic<pid_t> tid_{0};
  sockaddr_in out_;
  std::vector<int> fds_;
  std::vector<std::uint16_t> ports_;
  int tx_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// One measured configuration of one run.
struct Result {
  Samples rt;           // round trip, us
  std::uint64_t lost = 0;
  double in_p50 = 0, in_p99 = 0, in_p999 = 0;  // hub-internal histogram, us
  std::uint64_t in_count = 0;
  double idle_cpu = 0, load_cpu = 0;  // % of one core
  std::uint64_t malformed = 0;
  bool hub = false;
};

// Starts `binary` with T mmh-osc trackers and an mmh-osc output to `rx_port`, waits for it
// to stream, measures idle CPU then the load. Throws with the hub's log on failure.
Result measure_hub(const Options& o, const std::string& binary, int rx_fd, std::uint16_t rx_port) {
  std::vector<std::uint16_t> ports;
  {
    std::vector<int> probes;
    for (int i = 0; i < o.trackers; ++i) {
      std::uint16_t p;
      probes.push_back(udp_socket(0, &p));
      ports.push_back(p);
    }
    for (int fd : probes) ::close(fd);
  }
  testing::TempDir dir("mh_bench");
  std::string cfg = "[[output]]\ntype = \"mmh-osc\"\nhost = \"127.0.0.1\"\nport = " + std::to_string(rx_port) + "\n";
  for (int i = 0; i < o.trackers; ++i)
    cfg += "[[tracker]]\nid = " + std::to_string(i + 1) + "\ntype = \"mmh-osc\"\nhost = \"127.0.0.1\"\nport = " +
           std::to_string(ports[static_cast<std::size_t>(i)]) + "\n";
  const auto config = dir.write("bench.toml", cfg);
  const auto status_path = dir.path() / "status.json";
  testing::HubProcess hub(binary, {"run", config.string(), "--quiet", "--http", "off", "--log-level", "warn", "--status-json", status_path.string()},
                          dir.path() / "hub.log");
  // Wait for the hub to listen (a short probe run), then let skeletons time out.
  for (int attempt = 0;; ++attempt) {
    std::uint64_t lost = 0;
    Options probe = o;
    probe.rate = 20;
    auto s = drive(probe, ports, rx_fd, 0.5, lost);
    if (lost < static_cast<std::uint64_t>(0.5 * 20 * o.trackers * o.skeletons)) break;
    if (attempt > 20 || !hub.running()) throw std::runtime_error("hub did not come up:\n" + hub.log());
  }
  std::this_thread::sleep_for(std::chrono::seconds(1));

  Result r;
  r.hub = true;
  const double idle_s = 3.0;
  const std::int64_t idle0 = process_cpu_ns(hub.pid()), t_idle0 = now_ns();
  std::this_thread::sleep_for(std::chrono::duration<double>(idle_s));
  r.idle_cpu = 100.0 * (process_cpu_ns(hub.pid()) - idle0) / static_cast<double>(now_ns() - t_idle0);

  const std::int64_t cpu0 = process_cpu_ns(hub.pid()), t0 = now_ns();
  r.rt = drive(o, ports, rx_fd, o.seconds, r.lost);
  r.load_cpu = 100.0 * (process_cpu_ns(hub.pid()) - cpu0) / static_cast<double>(now_ns() - t0);
  hub.stop(SIGTERM);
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
  for (const auto& t : status["trackers"]) r.malformed += t["malformed"].get<std::uint64_t>();
  return r;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void print_run(const Options& o, const std::vector<std::string>& names, const std::vector<Result>& results) {
  std::cout << "| measurement | samples | p50 us | p99 us | p99.9 us | lost |\n|---|---|---|---|---|---|\n";
  const Result& base = results[0];
  auto row = [](const std::string& name, const Samples& s, std::uint64_t lost) {
    std::printf("| %s | %zu | %.1f | %.1f | %.1f | %llu |\n", name.c_str(), s.us.size(), s.pct(0.5), s.pct(0.99),
                s.pct(0.999), static_cast<unsigned long long>(lost));
  };
  row("baseline: forwarder thread, round trip", base.rt, base.lost);
  for (std::size_t i = 1; i < results.size(); ++i) {
    const Result& r = results[i];
    const std::string& n = names[i];
    row(n + ", round trip", r.rt, r.lost);
    std::printf("| %s minus baseline (hub-added, external) | | %.1f | %.1f | %.1f | |\n", n.c_str(),
                r.rt.pct(0.5) - base.rt.pct(0.5), r.rt.pct(0.99) - base.rt.pct(0.99), r.rt.pct(0.999) - base.rt.pct(0.999));
    std::printf("| %s internal: datagram received -> sent (histogram, ~4%% buckets) | %llu | %.1f | %.1f | %.1f | |\n",
                n.c_str(), static_cast<unsigned long long>(r.in_count), r.in_p50, r.in_p99, r.in_p999);
  }
  std::printf("\nbaseline forwarder thread CPU under the load, %% of one core: %.2f\n", base.load_cpu);
  for (std::size_t i = 1; i < results.size(); ++i) {
    const Result& r = results[i];
    std::printf("%s: ratio of round-trip medians to baseline %.2f; CPU, all threads, %% of one core: idle %.2f, under load %.2f; malformed %llu\n",
                names[i].c_str(), r.rt.pct(0.5) / std::max(base.rt.pct(0.5), 1e-9), r.idle_cpu, r.load_cpu,
                static_cast<unsigned long long>(r.malformed));
  }
  (void)o;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    const double v = std::atof(argv[i + 1]);
    if (k == "--seconds") o.seconds = v;
    else if (k == "--trackers") o.trackers = static_cast<int>(v);
    else if (k == "--skeletons") o.skeletons = static_cast<int>(v);
    else if (k == "--rate") o.rate = v;
    else if (k == "--runs") o.runs = std::max(1, static_cast<int>(v));
    else if (k == "--hub") o.hubs.push_back(argv[i + 1]);
    else {
      std::cerr << "usage: bench_hub_latency [--seconds N] [--trackers N] [--skeletons N] [--rate HZ] [--runs N] "
                   "[--hub PATH]...\n";
      return 2;
    }
  }
  if (o.hubs.empty()) o.hubs.push_back(MH_BINARY);
  std::vector<std::string> names{"baseline"};
  for (std::size_t i = 0; i < o.hubs.size(); ++i)
    names.push_back(o.hubs.size() == 1 ? std::string("motionhub") : "hub " + std::to_string(i + 1));

  std::uint16_t rx_port;
  const int rx_fd = udp_socket(0, &rx_port);
  std::cout << "load: " << o.trackers << " trackers x " << o.skeletons << " skeletons x " << o.rate << " Hz = "
            << o.trackers * o.skeletons * o.rate << " datagrams/s in and out, " << o.seconds
            << " s per measurement, first 1 s discarded, " << o.runs << " run(s)\n";
  for (std::size_t i = 0; i < o.hubs.size(); ++i)
    if (o.hubs.size() > 1) std::cout << names[i + 1] << ": " << o.hubs[i] << "\n";

  std::vector<std::vector<Result>> runs;
  for (int run = 0; run < o.runs; ++run) {
    std::vector<Result> results(1);
    {  // Baseline first, in the same run.
      Forwarder fwd(o.trackers, rx_port);
      const std::int64_t cpu0 = fwd.cpu_ns(), t0 = now_ns();
      results[0].rt = drive(o, fwd.ports(), rx_fd, o.seconds, results[0].lost);
      results[0].load_cpu = 100.0 * (fwd.cpu_ns() - cpu0) / static_cast<double>(now_ns() - t0);
    }
    for (const auto& binary : o.hubs) {
      try {
        results.push_back(measure_hub(o, binary, rx_fd, rx_port));
      } catch (const std::exception& e) {
        std::cerr << e.what() << "\n";
        return 1;
      }
    }
    std::cout << "\nrun " << run + 1 << " of " << o.runs << "\n\n";
    print_run(o, names, results);
    std::cout.flush();
    runs.push_back(std::move(results));
  }

  if (o.runs > 1) {
    std::printf("\nmedian over %d runs (ratios and differences taken per run against that run's baseline)\n\n", o.runs);
    std::printf("| configuration | RT p50 us | RT p99 us | RT p99.9 us | RT p50 / baseline | internal p50 us | internal p99 us | internal p99.9 us | CPU %% load | CPU %% idle |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
    for (std::size_t c = 0; c < names.size(); ++c) {
      std::map<std::string, std::vector<double>> m;
      for (const auto& r : runs) {
        const Result& x = r[c];
        m["p50"].push_back(x.rt.pct(0.5));
        m["p99"].push_back(x.rt.pct(0.99));
        m["p999"].push_back(x.rt.pct(0.999));
        m["ratio"].push_back(x.rt.pct(0.5) / std::max(r[0].rt.pct(0.5), 1e-9));
        m["i50"].push_back(x.in_p50);
        m["i99"].push_back(x.in_p99);
        m["i999"].push_back(x.in_p999);
        m["cpu"].push_back(x.load_cpu);
        m["idle"].push_back(x.idle_cpu);
      }
      if (c == 0)
        std::printf("| %s | %.1f | %.1f | %.1f | 1.00 | | | | %.2f | |\n", names[c].c_str(), median(m["p50"]),
                    median(m["p99"]), median(m["p999"]), median(m["cpu"]));
      else
        std::printf("| %s | %.1f | %.1f | %.1f | %.2f | %.1f | %.1f | %.1f | %.2f | %.2f |\n", names[c].c_str(),
                    median(m["p50"]), median(m["p99"]), median(m["p999"]), median(m["ratio"]), median(m["i50"]),
                    median(m["i99"]), median(m["i999"]), median(m["cpu"]), median(m["idle"]));
    }
  }
  ::close(rx_fd);
  return 0;
}
