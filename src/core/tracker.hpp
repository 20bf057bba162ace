// The tracker plug-in interface: what every source of skeletons implements.
//
// A tracker runs on its own thread (owned by the hub) inside run(), filling frames in
// place in its own lock-free ring via TrackerContext and returning when a stop is
// requested. A UDP tracker hands its sockets and decoder to net::receive_loop, which
// serves them from the hub's network loop while its thread parks (no wake-up per burst). It converts its system's skeleton into the hub's 21-joint model in its own
// coordinate frame; the hub then applies the tracker's transform, maps body ids, times
// skeletons out and classifies posture. See docs/writing-a-tracker.md.
#pragma once

#include <spdlog/logger.h>

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <initializer_list>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include "core/params.hpp"
#include "core/skeleton.hpp"
#include "core/stats.hpp"
#include "core/time.hpp"

namespace mh::core {

// Retrying: the tracker failed (an exception from run(), or its port or device was not
// available when it was created) and the hub starts a fresh instance after a backoff.
// Failed: it cannot run with its configuration; the hub does not retry it.
enum class TrackerState : std::uint8_t { Configured, Running, Stopped, Finished, Failed, Retrying };
std::string_view name(TrackerState s);

// The tracker cannot start now for a reason outside its configuration: its UDP port is
// held by another process, its device is unplugged. A factory (or run()) throws it; the
// hub keeps the tracker and retries it with backoff, the other trackers run on, and
// `motionhub validate` reports it like a ConfigError (which it is a kind of, with a key).
class UnavailableError : public ConfigError {
 public:
  using ConfigError::ConfigError;
};

// Counters of one tracker. Thread-safety: written by the tracker and hub threads,
// read by anyone (relaxed atomics; values are monotonic counts).
struct TrackerStats {
  std::atomic<std::uint64_t> frames{0};     // frames published to the hub
  std::atomic<std::uint64_t> malformed{0};  // packets/records rejected as malformed
  std::atomic<std::uint64_t> dropped{0};    // frames lost because the hub ring was full
  std::atomic<std::uint64_t> gaps{0};       // frames the source skipped (sequence gaps)
  std::atomic<std::uint64_t> skeletons_rejected{0};  // no free hub id (more than 1000 bodies)
  std::atomic<std::int64_t> last_frame_ns{0};
  std::atomic<TrackerState> state{TrackerState::Configured};
  SharedText last_error;
  // Retries (written by the hub): failures in a row since the tracker last ran fine for a
  // while, restarts since it was started, and when the next attempt is due (steady ns,
  // 0 = none pending).
  std::atomic<std::uint32_t> attempt{0};
  std::atomic<std::uint64_t> restarts{0};
  std::atomic<std::int64_t> next_retry_ns{0};
};

template <typename T>
class SpscRing;
class Waker;
class EventLoop;

// The tracker's handle on the hub, valid for the duration of run().
// Thread-safety: for use by the tracker thread only (stop_requested from any thread).
class TrackerContext {
 public:
  TrackerContext(TrackerId id, std::stop_token stop, SpscRing<Frame>& ring, Waker& waker,
                 TrackerStats& stats, std::shared_ptr<spdlog::logger> log);

  TrackerId tracker_id() const { return id_; }
  bool stop_requested() const { return stop_.stop_requested(); }
  const std::stop_token& stop_token() const { return stop_; }
  // A descriptor that becomes readable when a stop is requested (an eventfd; never read),
  // for trackers that poll(): add it to the poll set and a stop ends the wait at once
  // instead of after the poll timeout. -1 if the system gave none (then poll times out).
  int stop_fd() const { return stop_fd_.fd; }

  // A frame to fill in place, with skeletons cleared, or nullptr when the hub is behind
  // (counted as dropped). Call publish() to hand it over; a frame not published is reused.
  Frame* begin_frame();
  // Hands the frame from begin_frame() to the hub. Sets tracker id and, if the tracker
  // left it 0, the receive time; wakes the hub.
  void publish();

  // The loop that serves this tracker's sockets (net::receive_loop attaches to it and the
  // tracker thread parks), or nullptr: the tracker serves them on its own thread. Set by
  // whoever runs the tracker, before run(). `loop_drains_ring`: the loop's thread is the
  // ring's consumer and drains it after every dispatch, so publish() needs no wake-up.
  void set_event_loop(EventLoop* loop, bool loop_drains_ring) {
    loop_ = loop;
    loop_drains_ring_ = loop_drains_ring;
  }
  EventLoop* event_loop() const { return loop_; }
  // While a loop that drains the ring publishes for this tracker (net::receive_loop sets it).
  void set_publish_quietly(bool quiet) { quiet_publish_ = quiet && loop_drains_ring_; }

  // Sleeps until `t` or a stop request. Returns false if stopping.
  bool sleep_until(Clock::time_point t);

  TrackerStats& stats() { return stats_; }
  spdlog::logger& log() { return *log_; }
  // Counts a malformed packet and logs `why` at most once a second.
  void report_malformed(std::string_view why);
  // Records the error for status and logs it at most once a second.
  void report_error(std::string_view what);

 private:
  TrackerId id_;
  std::stop_token stop_;
  SpscRing<Frame>& ring_;
  Waker& waker_;
  TrackerStats& stats_;
  std::shared_ptr<spdlog::logger> log_;
  Frame* pending_ = nullptr;
  EventLoop* loop_ = nullptr;
  bool loop_drains_ring_ = false;
  bool quiet_publish_ = false;
  RateLimiter malformed_limit_, error_limit_;
  std::mutex sleep_mutex_;
  std::condition_variable_any sleep_cv_;
  struct OwnedFd {
    int fd = -1;
    OwnedFd();
    ~OwnedFd();
    OwnedFd(const OwnedFd&) = delete;
    OwnedFd& operator=(const OwnedFd&) = delete;
  };
  struct SignalFd {
    int fd;
    void operator()() const noexcept;
  };
  OwnedFd stop_fd_;                          // before stop_wake_: outlives the callback
  std::stop_callback<SignalFd> stop_wake_;  // runs on the thread that requests the stop
};

class Tracker {
 public:
  virtual ~Tracker() = default;
  // Runs on the tracker thread until ctx.stop_requested(). Returning early means the
  // source finished (e.g. a file played once); throwing marks the tracker Failed.
  virtual void run(TrackerContext& ctx) = 0;
  // Live properties for status displays (file length, playback position, peers...).
  // Called from any thread: implementations read atomics only.
  virtual nlohmann::json info() const { return nlohmann::json::object(); }
  // Run-time commands such as "pause", "seek" (playback sources). Any thread.
  // Returns false with `error` set when the command is unknown or invalid.
  virtual bool command(const std::string& name, const nlohmann::json& args, std::string& error) {
    (void)args;
    error = "unknown command '" + name + "'";
    return false;
  }
};

// How well a tracker type measures each joint, as fusion weighs it: relative inverse
// variances per joint (1 = the neutral weight; 10 = a tenth of the variance), for positions
// and for rotations. Declared on the tracker's type (TrackerType::accuracy), beside its code
// and reasoned from its sensor; a fusion group starts each member from its type's profile,
// then applies the group's `accuracy` / `rotation_accuracy` overrides. Plain value.
struct AccuracyProfile {
  std::array<float, kJointCount> position;
  std::array<float, kJointCount> rotation;

  // Inline, so a tracker's conversion code can declare its profile without linking the
  // rest of core (the fuzz targets build those files alone).
  static AccuracyProfile uniform(float position, float rotation) {
    AccuracyProfile a;
    a.position.fill(position);
    a.rotation.fill(rotation);
    return a;
  }
  // The weight a type without a declared profile gets: 1 everywhere.
  static AccuracyProfile neutral() { return uniform(1.0f, 1.0f); }
  AccuracyProfile& set_position(std::initializer_list<Joint> joints, float weight) {
    for (Joint j : joints) position[index(j)] = weight;
    return *this;
  }
  AccuracyProfile& set_rotation(std::initializer_list<Joint> joints, float weight) {
    for (Joint j : joints) rotation[index(j)] = weight;
    return *this;
  }
  // {"position": {"default": w, "HAND_L": w2, ...}, "rotation": {...}}: the most common
  // weight as `default` plus every joint that differs (the form of a fusion group's
  // accuracy tables, so it can be copied into a config and edited).
  nlohmann::json to_json() const;
  bool operator==(const AccuracyProfile&) const = default;
};

// Where a factory resolves relative paths and finds shipped data.
struct FactoryEnv {
  std::string base_dir;  // directory of the config file ("" for the embedded default)
  std::string data_dir;  // MotionHub's shipped data directory
  // The hub's status snapshot (trackers with their types, transforms and info), set by
  // the hub for the plug-ins it creates. Call it from a plug-in's own thread, never from
  // start(), on_frame() or a factory (the hub may hold its control lock there).
  std::function<nlohmann::json()> hub_status;
  // Type of every tracker in the hub when a processor is created (tracker id -> type id),
  // so a fusion group can pick per-type default accuracies for its members. A snapshot:
  // trackers added later are not in it.
  std::map<TrackerId, std::string> tracker_types;
  // The accuracy profile of every registered tracker type that declares one (type id ->
  // profile), set by the hub for processors: a fusion group weights its members by it.
  std::map<std::string, AccuracyProfile> tracker_accuracy;
};

// Resolves a tracker's input file like the file trackers do (absolute; else against the
// config file's directory, then, with `search_data_dir`, the data directory) and checks it
// is a regular file. `kind` names what is expected ("BVH file"). Throws ConfigError(key)
// for a missing file, a directory ("'/etc' is a directory, expected a BVH file") or any
// other non-regular file (device, FIFO, socket). Setup only.
std::string resolve_input_file(const std::string& file, const FactoryEnv& env, std::string_view kind,
                               bool search_data_dir = true, const std::string& key = "file");

// A registered tracker type. `id` is the config string ("bvh"); never an ordinal.
struct TrackerType {
  std::string id;
  std::string name;
  std::string description;
  std::vector<ParamSpec> params;
  std::function<std::unique_ptr<Tracker>(const Params&, const FactoryEnv&)> create;
  // How well this type measures each joint, for fusion (set in the type's registration
  // function). Every built-in type declares one; absent = fusion warns and weighs 1.
  std::optional<AccuracyProfile> accuracy;
};

// The profiles `types` declare (type id -> profile; types that declare none are absent), as
// the hub passes them to processors in FactoryEnv::tracker_accuracy.
std::map<std::string, AccuracyProfile> declared_accuracy(const std::vector<TrackerType>& types);

}  // namespace mh::core
