// The real-time engine: owns tracker threads, the hub thread and the outputs.
//
// Data flows one way: each tracker fills frames in its own lock-free ring, a file or
// device tracker from its own thread, a UDP tracker from the hub's network loop (an epoll
// set of every UDP tracker's sockets that the hub thread sleeps in, so a datagram burst
// costs one wake-up: its tracker thread only supervises and parks). The hub thread drains
// the rings, applies each tracker's transform (into hub
// space), maps source body ids to stable hub ids, times out lost skeletons, classifies
// posture, and hands every frame to the outputs. Frames are processed in place in the
// ring slot: the hot path does not allocate, lock or log.
//
// Control operations (add/remove/start/stop/enable/transform, outputs) may be called from
// any thread at any time while others keep streaming. Structural changes are prepared on
// the caller's thread (factories, thread start/join) and handed to the hub thread as
// small commands, so the hub thread never waits on a factory or a join.
#pragma once

#include <spdlog/logger.h>

#include <array>
#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/event_loop.hpp"
#include "core/math.hpp"
#include "core/processor.hpp"
#include "core/registry.hpp"
#include "core/stats.hpp"
#include "core/waker.hpp"

namespace mh::hub {

// One tracker as configured. `params` holds the type's own keys, validated.
struct TrackerConfig {
  core::TrackerId id = 0;
  std::string type;
  std::string name;  // display name; defaults to "<type> <id>"
  bool enabled = true;
  core::TransformSpec transform;
  nlohmann::json params = nlohmann::json::object();
  // Optional stages the hub's tracker decorator wraps around the instance (null = none):
  // `simulate` degrades the source (noise, latency, dropout...), `filter` smooths it.
  nlohmann::json simulate;
  nlohmann::json filter;
};

struct OutputConfig {
  std::string type;
  std::string name;
  nlohmann::json params = nlohmann::json::object();
};

// How a tracker that fails at run time (or whose port or device is not available when it
// is created) is retried: a fresh instance after `initial_s`, doubling up to `max_s`; once
// a run has lasted `reset_after_s`, its next failure starts again from `initial_s`.
struct RetryPolicy {
  double initial_s = 0.5;
  double max_s = 10.0;
  double reset_after_s = 10.0;
};

// Which thread runs the network loop that serves every UDP tracker's sockets.
//   Hub: the hub thread itself; a datagram burst is received, decoded, processed and sent
//        in one wake-up (the default: measured fastest, docs/PERFORMANCE.md).
//   Io:  one I/O thread that hands frames to the hub thread through its waker (two
//        wake-ups per burst; kept for comparison and for pinning the I/O on its own core).
enum class NetworkThread : std::uint8_t { Hub, Io };

struct HubOptions {
  double skeleton_timeout_s = 0.5;  // a skeleton not seen for this long is removed
  std::size_t ring_capacity = 64;   // frames buffered per tracker between its thread and the hub
  RetryPolicy retry;
  NetworkThread network_thread = NetworkThread::Hub;
};

// Validates `cfg.params` against the type's ParamSpecs in place (defaults filled in).
// Throws core::ConfigError naming the key. Also checks id range and transform scale.
void validate_tracker_config(const core::Registry& registry, TrackerConfig& cfg);
void validate_processor_config(const core::Registry& registry, TrackerConfig& cfg);
void validate_output_config(const core::Registry& registry, OutputConfig& cfg);

// Thread-safety: all public member functions may be called from any thread, except that
// the destructor must not race with other calls.
class Hub {
 public:
  Hub(const core::Registry& registry, HubOptions options, core::FactoryEnv env,
      std::shared_ptr<spdlog::logger> log);
  ~Hub();
  Hub(const Hub&) = delete;
  Hub& operator=(const Hub&) = delete;

  // Starts the hub thread (trackers added before start() are started with it).
  void start();
  // Stops every tracker, the hub thread and the outputs. Idempotent; bounded time.
  void stop();

  // Validates, creates and (if `cfg.enabled` and `start_now`) starts a tracker.
  // Throws core::ConfigError on a bad config or a duplicate id. A tracker that cannot be
  // created now for a reason outside its config (core::UnavailableError: its port is in
  // use) is added anyway, in state "retrying": the hub retries it with backoff.
  void add_tracker(TrackerConfig cfg, bool start_now = true);
  // Stops and removes a tracker; its skeletons are reported lost. False if unknown.
  bool remove_tracker(core::TrackerId id);
  // (Re)starts a stopped, finished, failed or retrying tracker (at once, without waiting
  // out the backoff) with a fresh instance of its type.
  void start_tracker(core::TrackerId id);
  void stop_tracker(core::TrackerId id);
  // A disabled tracker keeps running but its frames are dropped at the hub.
  void set_enabled(core::TrackerId id, bool enabled);
  void set_transform(core::TrackerId id, const core::TransformSpec& transform);
  // Forwards a run-time command ("pause", "seek", ...) to the tracker instance.
  bool tracker_command(core::TrackerId id, const std::string& name, const nlohmann::json& args,
                       std::string& error);

  // Creates and starts an output; returns its index. Throws core::ConfigError.
  std::size_t add_output(OutputConfig cfg);
  // Adds an output instance made by the caller (e.g. the control server's live feed).
  std::size_t add_output(OutputConfig cfg, std::unique_ptr<core::Output> instance);
  bool remove_output(std::size_t index);

  // Adds a processor (e.g. a fusion group) whose frames enter the hub as tracker `cfg.id`.
  // It is listed, removed, enabled and disabled like a tracker. The first form creates it
  // from the registry's processor type `cfg.type`; the second takes an instance (tests).
  // Throws core::ConfigError on a bad config or a duplicate id.
  void add_processor(TrackerConfig cfg);
  void add_processor(TrackerConfig cfg, std::unique_ptr<core::Processor> processor);
  std::vector<TrackerConfig> processor_configs() const;

  std::vector<TrackerConfig> tracker_configs() const;
  std::vector<OutputConfig> output_configs() const;
  bool has_tracker(core::TrackerId id) const;

  // A snapshot for status lines, `motionhub` status output and the control API.
  nlohmann::json status() const;

  // Hub-added latency, receive time to outputs done, ns (hub thread writes).
  const core::LatencyHistogram& latency() const { return latency_; }
  std::uint64_t frames_processed() const { return frames_processed_.load(std::memory_order_relaxed); }

  // Observers called on the hub thread (e.g. tests); must not block. Set before start().
  void set_event_observer(std::function<void(const core::HubEvent&)> f) { event_observer_ = std::move(f); }

 private:
  struct TrackerSlot;
  struct OutputSlot;
  using Command = std::function<void()>;

  void hub_loop(std::stop_token st);
  // Processes what the trackers published (bounded per ring), then (with `flush`) flushes
  // the outputs. True if there was anything.
  bool drain_rings(bool flush = true);
  void flush_outputs();
  void run_commands();
  // Runs `cmd` on the hub thread and waits for it (or runs it here if the hub is stopped).
  void on_hub_thread(Command cmd);
  void process(TrackerSlot& slot, core::Frame& frame, std::int64_t now, bool from_processor);
  void poll_processors(std::int64_t now, std::int64_t& next);
  void expire(TrackerSlot& slot, std::int64_t now, std::int64_t& next_deadline);
  void emit(const core::HubEvent& e);
  std::size_t add_output_locked(OutputConfig cfg, std::unique_ptr<core::Output> instance);
  // Starts the slot's thread. `instance` null: the thread creates one; with `pending_error`
  // set, only after the first backoff (the creation just failed with it, under `pending_key`).
  void start_slot(TrackerSlot& slot, std::unique_ptr<core::Tracker> instance, std::string pending_error = {},
                  std::string pending_key = {});
  // The tracker thread: run, and on failure retry with a fresh instance after a backoff.
  void run_slot(TrackerSlot& slot, std::stop_token st, std::string pending_error, std::string pending_key);
  void stop_slot(TrackerSlot& slot);
  std::shared_ptr<TrackerSlot> find(core::TrackerId id) const;
  std::unique_ptr<core::Tracker> create_tracker(const TrackerConfig& cfg) const;

  const core::Registry& registry_;
  const HubOptions options_;
  core::FactoryEnv env_;
  std::shared_ptr<spdlog::logger> log_;

  // Control side: guarded by control_mutex_. Structural changes happen under it, so two
  // control calls never interleave.
  mutable std::mutex control_mutex_;
  std::map<core::TrackerId, std::shared_ptr<TrackerSlot>> slots_;
  std::vector<std::shared_ptr<OutputSlot>> outputs_;

  // Hub thread side.
  std::vector<std::shared_ptr<TrackerSlot>> hub_slots_;
  std::vector<std::shared_ptr<OutputSlot>> hub_outputs_;
  std::vector<core::Frame> processor_frames_;  // scratch for processor output (preallocated)
  std::int64_t processors_due_ns_ = INT64_MAX;
  std::function<void(const core::HubEvent&)> event_observer_;
  std::int64_t rate_window_start_ns_ = 0;

  // Command hand-off to the hub thread.
  std::mutex command_mutex_;
  std::vector<Command> commands_;
  std::atomic<bool> commands_pending_{false};

  core::Waker waker_;
  // The network loop: on the hub thread (sleeps on waker_) or on io_thread_ (io_waker_).
  core::Waker io_waker_;
  core::EventLoop net_loop_;
  std::jthread io_thread_;
  bool drained_in_loop_ = false;  // hub thread: the network loop's dispatches processed frames
  bool outputs_dirty_ = false;  // hub thread: frames went out since the last flush
  std::array<std::int64_t, 64> unflushed_receive_ns_{};  // their receive times, for latency_
  std::size_t unflushed_ = 0;
  std::jthread hub_thread_;
  std::atomic<bool> running_{false};

  core::LatencyHistogram latency_;
  std::atomic<std::uint64_t> frames_processed_{0};
  std::atomic<std::uint64_t> skeletons_out_{0};
  std::atomic<double> output_skeleton_rate_{0};
  std::uint64_t skeletons_at_window_start_ = 0;
  std::int64_t started_ns_ = 0;
};

}  // namespace mh::hub
