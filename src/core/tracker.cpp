#include "core/tracker.hpp"

#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <condition_variable>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <mutex>

#include "core/spsc_ring.hpp"
#include "core/waker.hpp"

namespace mh::core {

std::string_view name(TrackerState s) {
  switch (s) {
    case TrackerState::Configured: return "configured";
    case TrackerState::Running: return "running";
    case TrackerState::Stopped: return "stopped";
    case TrackerState::Finished: return "finished";
    case TrackerState::Failed: return "failed";
    case TrackerState::Retrying: return "retrying";
  }
  return "?";
}

namespace {
// A float weight as the double it was written as (0.6f prints 0.6, not 0.6000000238...).
double written(float v) { return std::strtod(fmt::format("{}", v).c_str(), nullptr); }

nlohmann::json weights_json(const std::array<float, kJointCount>& w) {
  // The most common weight is the default (the first of equally common ones).
  float common = w[0];
  std::size_t best = 0;
  for (float v : w) {
    const auto n = static_cast<std::size_t>(std::count(w.begin(), w.end(), v));
    if (n > best) best = n, common = v;
  }
  nlohmann::json j = {{"default", written(common)}};
  for (std::size_t i = 0; i < kJointCount; ++i)
    if (w[i] != common) j[std::string(kJoints[i].name)] = written(w[i]);
  return j;
}
}  // namespace

nlohmann::json AccuracyProfile::to_json() const {
  return {{"position", weights_json(position)}, {"rotation", weights_json(rotation)}};
}

std::map<std::string, AccuracyProfile> declared_accuracy(const std::vector<TrackerType>& types) {
  std::map<std::string, AccuracyProfile> out;
  for (const auto& t : types)
    if (t.accuracy) out.emplace(t.id, *t.accuracy);
  return out;
}

TrackerContext::TrackerContext(TrackerId id, std::stop_token stop, SpscRing<Frame>& ring, Waker& waker,
                               TrackerStats& stats, std::shared_ptr<spdlog::logger> log)
    : id_(id),
      stop_(std::move(stop)),
      ring_(ring),
      waker_(waker),
      stats_(stats),
      log_(std::move(log)),
      stop_wake_(stop_, SignalFd{stop_fd_.fd}) {}

// Non-blocking, so the stop callback (on the requesting thread) can never block on it:
// the counter only saturates after 2^64-1 writes.
TrackerContext::OwnedFd::OwnedFd() : fd(::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK)) {}
TrackerContext::OwnedFd::~OwnedFd() {
  if (fd >= 0) ::close(fd);
}

void TrackerContext::SignalFd::operator()() const noexcept {
  if (fd < 0) return;
  const std::uint64_t one = 1;
  [[maybe_unused]] const auto n = ::write(fd, &one, sizeof(one));
}

Frame* TrackerContext::begin_frame() {
  pending_ = ring_.try_reserve();
  if (!pending_) {
    stats_.dropped.fetch_add(1, std::memory_order_relaxed);
    return nullptr;
  }
  pending_->clear_skeletons();
  pending_->source_time_ns = kNoTime;
  pending_->receive_time_ns = 0;
  return pending_;
}

void TrackerContext::publish() {
  if (!pending_) return;
  pending_->tracker_id = id_;
  if (pending_->receive_time_ns == 0) pending_->receive_time_ns = now_ns();
  stats_.last_frame_ns.store(pending_->receive_time_ns, std::memory_order_relaxed);
  stats_.frames.fetch_add(1, std::memory_order_relaxed);
  pending_ = nullptr;
  ring_.commit();
  if (!quiet_publish_) waker_.notify();
}

bool TrackerContext::sleep_until(Clock::time_point t) {
  // condition_variable_any wakes immediately on a stop request. It and its mutex are
  // members because libstdc++'s constructor allocates; nothing else ever takes the lock.
  std::unique_lock lock(sleep_mutex_);
  return !sleep_cv_.wait_until(lock, stop_, t, [] { return false; }) && !stop_.stop_requested();
}

void TrackerContext::report_malformed(std::string_view why) {
  stats_.malformed.fetch_add(1, std::memory_order_relaxed);
  std::uint64_t suppressed = 0;
  if (malformed_limit_.allow(suppressed))
    log_->warn("malformed input dropped: {}{}", why,
               suppressed ? fmt::format(" ({} more since last report)", suppressed) : std::string());
}

void TrackerContext::report_error(std::string_view what) {
  stats_.last_error.set(std::string(what));
  std::uint64_t suppressed = 0;
  if (error_limit_.allow(suppressed))
    log_->error("{}{}", what, suppressed ? fmt::format(" ({} more since last report)", suppressed) : std::string());
}

std::string resolve_input_file(const std::string& file, const FactoryEnv& env, std::string_view kind,
                               bool search_data_dir, const std::string& key) {
  namespace fs = std::filesystem;
  const std::string what(kind);
  const fs::path p(file);
  std::vector<fs::path> tried;
  if (p.is_absolute()) {
    tried.push_back(p);
  } else {
    tried.push_back(env.base_dir.empty() ? fs::current_path() / p : fs::path(env.base_dir) / p);
    if (search_data_dir && !env.data_dir.empty()) tried.push_back(fs::path(env.data_dir) / p);
  }
  for (const auto& t : tried) {
    std::error_code ec;
    const auto st = fs::status(t, ec);
    if (ec || !fs::exists(st)) continue;
    const std::string shown = p.is_absolute() ? file : t.lexically_normal().string();
    // Checked here because an ifstream opens a directory without complaint and then
    // reports a nonsense size (a directory once read as "file larger than 2048 MiB").
    if (fs::is_directory(st)) throw ConfigError(key, "'" + shown + "' is a directory, expected a " + what);
    if (!fs::is_regular_file(st)) {
      const char* type = fs::is_character_file(st) ? "a character device"
                         : fs::is_block_file(st)   ? "a block device"
                         : fs::is_fifo(st)         ? "a FIFO"
                         : fs::is_socket(st)       ? "a socket"
                                                   : "not a regular file";
      throw ConfigError(key, "'" + shown + "' is " + type + ", expected a " + what);
    }
    return p.is_absolute() ? file : t.lexically_normal().string();
  }
  if (p.is_absolute()) throw ConfigError(key, what + " '" + file + "' does not exist");
  std::string where;
  for (const auto& t : tried) where += (where.empty() ? "" : ", ") + t.string();
  throw ConfigError(key, what + " '" + file + "' not found (looked for " + where + ")");
}

}  // namespace mh::core
