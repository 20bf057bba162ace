#include "hub/hub.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <condition_variable>
#include <future>

#include <pthread.h>

#include "core/bone_agreement.hpp"
#include "core/posture.hpp"
#include "core/spsc_ring.hpp"
#include "core/time.hpp"
#include "hub/skeleton_ids.hpp"

namespace mh::hub {

using core::ConfigError;
using core::TrackerState;

namespace {

// Names the calling thread for top -H, perf and /proc (at most 15 characters).
void name_thread(const std::string& name) { ::pthread_setname_np(::pthread_self(), name.substr(0, 15).c_str()); }

constexpr std::size_t kFlushEverySources = 8;          // see hub_loop
constexpr std::int64_t kMaxIdleWaitNs = 250'000'000;   // housekeeping (rates) while idle
constexpr std::int64_t kRateWindowNs = 1'000'000'000;  // frame-rate averaging window

nlohmann::json transform_json(const core::TransformSpec& t) {
  auto v = [](const Eigen::Vector3d& x) { return nlohmann::json::array({x.x(), x.y(), x.z()}); };
  return {{"position", v(t.position)}, {"rotation", v(t.rotation_deg)}, {"scale", v(t.scale)}};
}

}  // namespace

struct Hub::TrackerSlot {
  TrackerSlot(TrackerConfig cfg, std::size_t ring_capacity, std::shared_ptr<spdlog::logger> logger)
      : config(std::move(cfg)), ring(ring_capacity), log(std::move(logger)), enabled(config.enabled) {}

  // Control side (control_mutex_).
  TrackerConfig config;
  // Replaced by the control side while its thread is joined, and by the tracker thread
  // between retries; instance_mutex guards the pointer for readers (status, commands).
  std::unique_ptr<core::Tracker> instance;
  mutable std::mutex instance_mutex;
  bool has_run = false;
  bool autostart = false;  // start with the hub
  std::jthread thread;

  // Shared: the ring between tracker thread and hub thread; atomics.
  core::SpscRing<core::Frame> ring;
  core::TrackerStats stats;
  std::shared_ptr<spdlog::logger> log;
  std::atomic<bool> enabled;
  std::atomic<double> fps{0};
  std::atomic<std::uint32_t> live_skeletons{0};

  // A processor (fusion group) instead of a tracker thread; called on the hub thread.
  std::unique_ptr<core::Processor> processor;

  // The tracker thread's backoff wait (woken by a stop request).
  std::mutex retry_mutex;
  std::condition_variable_any retry_cv;

  // Hub thread only.
  core::RigidTransform transform;
  SkeletonIdMap ids;
  core::FloorEstimator floor;
  std::uint64_t frames_at_window_start = 0;
};

struct Hub::OutputSlot {
  OutputConfig config;
  std::unique_ptr<core::Output> output;
  std::atomic<std::uint64_t> errors{0};
};

void validate_tracker_config(const core::Registry& registry, TrackerConfig& cfg) {
  const auto* type = registry.trackers.find(cfg.type);
  if (!type)
    throw ConfigError("type", "unknown tracker type '" + cfg.type + "' (known: " + registry.trackers.ids() + ")");
  if (cfg.id > core::kMaxTrackerId)
    throw ConfigError("id", "tracker id " + std::to_string(cfg.id) + " out of range (expected 0.." +
                                std::to_string(core::kMaxTrackerId) + ")");
  for (int i = 0; i < 3; ++i)
    if (!(cfg.transform.scale[i] > 0.0))
      throw ConfigError("transform.scale", "scale must be positive (mirroring belongs in the tracker's conversion)");
  if (cfg.name.empty()) cfg.name = cfg.type + " " + std::to_string(cfg.id);
  if (auto err = core::validate_params(type->params, cfg.params)) throw ConfigError(err->key, err->message);
}

void validate_processor_config(const core::Registry& registry, TrackerConfig& cfg) {
  const auto* type = registry.processors.find(cfg.type);
  if (!type)
    throw ConfigError("type", "unknown processor type '" + cfg.type + "' (known: " + registry.processors.ids() + ")");
  if (cfg.id > core::kMaxTrackerId)
    throw ConfigError("id", "id " + std::to_string(cfg.id) + " out of range (expected 0.." + std::to_string(core::kMaxTrackerId) + ")");
  if (cfg.name.empty()) cfg.name = cfg.type + " " + std::to_string(cfg.id);
  if (auto err = core::validate_params(type->params, cfg.params)) throw ConfigError(err->key, err->message);
}

void validate_output_config(const core::Registry& registry, OutputConfig& cfg) {
  const auto* type = registry.outputs.find(cfg.type);
  if (!type)
    throw ConfigError("type", "unknown output type '" + cfg.type + "' (known: " + registry.outputs.ids() + ")");
  if (cfg.name.empty()) cfg.name = cfg.type;
  if (auto err = core::validate_params(type->params, cfg.params)) throw ConfigError(err->key, err->message);
}

Hub::Hub(const core::Registry& registry, HubOptions options, core::FactoryEnv env,
         std::shared_ptr<spdlog::logger> log)
    : registry_(registry),
      options_(options),
      env_(std::move(env)),
      log_(std::move(log)),
      net_loop_(options.network_thread == NetworkThread::Hub ? waker_ : io_waker_) {
  if (!log_) log_ = spdlog::default_logger();
  env_.hub_status = [this] { return status(); };
  processor_frames_.resize(4);
}

Hub::~Hub() { stop(); }

void Hub::start() {
  std::lock_guard lock(control_mutex_);
  if (running_) return;
  started_ns_ = rate_window_start_ns_ = core::now_ns();
  hub_thread_ = std::jthread([this](std::stop_token st) {
    name_thread("mh-hub");
    hub_loop(st);
  });
  if (options_.network_thread == NetworkThread::Io)
    io_thread_ = std::jthread([this](std::stop_token st) {
      name_thread("mh-io");
      net_loop_.claim_thread();
      while (!st.stop_requested()) net_loop_.run_once(core::kNoDeadline);
      net_loop_.close();
    });
  running_ = true;
  for (auto& [id, slot] : slots_) {
    if (!slot->autostart) continue;
    // Without a fresh instance the tracker thread makes one: a config error there (its file
    // vanished since it was added) marks it failed, a port in use makes it retry.
    start_slot(*slot, (slot->instance && !slot->has_run) ? std::move(slot->instance) : nullptr);
  }
}

void Hub::stop() {
  std::vector<std::shared_ptr<OutputSlot>> outputs;
  {
    std::lock_guard lock(control_mutex_);
    // Every tracker is asked to stop before any is joined, so they wind down in parallel:
    // the stop costs the slowest tracker's exit, not the sum of them.
    for (auto& [id, slot] : slots_)
      if (slot->thread.joinable()) slot->thread.request_stop();
    for (auto& [id, slot] : slots_) stop_slot(*slot);
    if (io_thread_.joinable()) {
      io_thread_.request_stop();
      io_waker_.notify();
      io_thread_.join();
    }
    if (hub_thread_.joinable()) {
      hub_thread_.request_stop();
      waker_.notify();
      hub_thread_.join();
    }
    running_ = false;
    run_commands();  // anything queued while the hub thread was leaving
    outputs = outputs_;
  }
  // Outside the control lock: an output's own thread may still ask for status() while it
  // shuts down (a recorder closing its take).
  for (auto& o : outputs) o->output->stop();
}

std::unique_ptr<core::Tracker> Hub::create_tracker(const TrackerConfig& cfg) const {
  const auto* type = registry_.trackers.find(cfg.type);
  auto t = type->create(core::Params(cfg.params), env_);
  if (!t) throw ConfigError("type", "tracker type '" + cfg.type + "' returned no instance");
  if (!cfg.simulate.is_null() || !cfg.filter.is_null()) {
    if (!registry_.decorate_tracker)
      throw ConfigError(cfg.simulate.is_null() ? "filter" : "simulate", "tracker stages are not available in this build");
    t = registry_.decorate_tracker(std::move(t), cfg.simulate, cfg.filter, cfg.id);
  }
  return t;
}

void Hub::add_tracker(TrackerConfig cfg, bool start_now) {
  std::lock_guard lock(control_mutex_);
  validate_tracker_config(registry_, cfg);
  if (slots_.count(cfg.id)) throw ConfigError("id", "tracker id " + std::to_string(cfg.id) + " is already in use");
  std::unique_ptr<core::Tracker> instance;
  std::string unavailable, unavailable_key;
  try {
    instance = create_tracker(cfg);
  } catch (const core::UnavailableError& e) {
    // Not the config's fault (another process holds the port): keep the tracker, retry it.
    unavailable = e.what();
    unavailable_key = e.key();
  }

  auto logger = log_->clone(cfg.type + ":" + std::to_string(cfg.id));
  auto slot = std::make_shared<TrackerSlot>(cfg, options_.ring_capacity, std::move(logger));
  slot->transform = core::RigidTransform(cfg.transform);
  const auto id = cfg.id;
  on_hub_thread([this, slot, id] {
    hub_slots_.push_back(slot);
    emit({core::HubEvent::Kind::TrackerAdded, id, 0});
  });
  slots_[id] = slot;
  if (start_now && running_) {
    start_slot(*slot, std::move(instance), unavailable, unavailable_key);
  } else {
    slot->instance = std::move(instance);
    slot->autostart = start_now;
    if (!unavailable.empty()) slot->stats.last_error.set(unavailable);
  }
  log_->info("tracker {} '{}' ({}) added", id, slot->config.name, slot->config.type);
}

bool Hub::remove_tracker(core::TrackerId id) {
  std::lock_guard lock(control_mutex_);
  auto it = slots_.find(id);
  if (it == slots_.end()) return false;
  auto slot = it->second;
  stop_slot(*slot);
  on_hub_thread([this, slot, id] {
    slot->ids.clear([&](std::uint16_t sk) { emit({core::HubEvent::Kind::SkeletonLost, id, sk}); });
    std::erase(hub_slots_, slot);
    emit({core::HubEvent::Kind::TrackerRemoved, id, 0});
  });
  slots_.erase(it);
  log_->info("tracker {} removed", id);
  return true;
}

void Hub::start_tracker(core::TrackerId id) {
  std::lock_guard lock(control_mutex_);
  auto slot = find(id);
  if (!slot) throw ConfigError("id", "no tracker with id " + std::to_string(id));
  if (slot->processor) return;  // processors always run
  if (slot->stats.state == TrackerState::Running && slot->thread.joinable()) return;
  stop_slot(*slot);  // joins a finished or failed run, or ends a backoff wait
  // A tracker instance runs once: a restart gets a fresh one, so no state leaks across runs.
  std::unique_ptr<core::Tracker> instance;
  std::string unavailable, unavailable_key;
  try {
    instance = (slot->instance && !slot->has_run) ? std::move(slot->instance) : create_tracker(slot->config);
  } catch (const core::UnavailableError& e) {
    unavailable = e.what();
    unavailable_key = e.key();
  }
  if (running_) {
    start_slot(*slot, std::move(instance), unavailable, unavailable_key);
  } else {
    slot->instance = std::move(instance);
    slot->autostart = true;
  }
}

void Hub::stop_tracker(core::TrackerId id) {
  std::lock_guard lock(control_mutex_);
  auto slot = find(id);
  if (!slot) throw ConfigError("id", "no tracker with id " + std::to_string(id));
  slot->autostart = false;
  stop_slot(*slot);
  on_hub_thread([this, slot, id] {
    slot->ids.clear([&](std::uint16_t sk) { emit({core::HubEvent::Kind::SkeletonLost, id, sk}); });
    slot->live_skeletons = 0;
  });
}

void Hub::set_enabled(core::TrackerId id, bool enabled) {
  std::lock_guard lock(control_mutex_);
  auto slot = find(id);
  if (!slot) throw ConfigError("id", "no tracker with id " + std::to_string(id));
  slot->config.enabled = enabled;
  slot->enabled = enabled;
}

void Hub::set_transform(core::TrackerId id, const core::TransformSpec& transform) {
  std::lock_guard lock(control_mutex_);
  auto slot = find(id);
  if (!slot) throw ConfigError("id", "no tracker with id " + std::to_string(id));
  for (int i = 0; i < 3; ++i)
    if (!(transform.scale[i] > 0.0)) throw ConfigError("transform.scale", "scale must be positive");
  slot->config.transform = transform;
  const core::RigidTransform compiled(transform);
  on_hub_thread([slot, compiled] { slot->transform = compiled; });
}

bool Hub::tracker_command(core::TrackerId id, const std::string& name, const nlohmann::json& args,
                          std::string& error) {
  std::lock_guard lock(control_mutex_);
  auto slot = find(id);
  if (!slot) {
    error = "no tracker with id " + std::to_string(id);
    return false;
  }
  std::lock_guard instance_lock(slot->instance_mutex);
  if (!slot->instance) {
    error = "tracker " + std::to_string(id) + " has no running instance";
    return false;
  }
  return slot->instance->command(name, args, error);
}

void Hub::add_processor(TrackerConfig cfg) {
  validate_processor_config(registry_, cfg);
  core::FactoryEnv env = env_;
  {
    std::lock_guard lock(control_mutex_);
    for (const auto& [id, slot] : slots_)
      if (!slot->processor) env.tracker_types[id] = slot->config.type;
  }
  env.tracker_accuracy = core::declared_accuracy(registry_.trackers.all());
  auto p = registry_.processors.find(cfg.type)->create(core::Params(cfg.params), env);
  if (!p) throw ConfigError("type", "processor type '" + cfg.type + "' returned no instance");
  add_processor(std::move(cfg), std::move(p));
}

void Hub::add_processor(TrackerConfig cfg, std::unique_ptr<core::Processor> processor) {
  std::lock_guard lock(control_mutex_);
  if (cfg.id > core::kMaxTrackerId) throw ConfigError("id", "id " + std::to_string(cfg.id) + " out of range");
  if (slots_.count(cfg.id)) throw ConfigError("id", "tracker id " + std::to_string(cfg.id) + " is already in use");
  if (cfg.name.empty()) cfg.name = cfg.type + " " + std::to_string(cfg.id);
  auto slot = std::make_shared<TrackerSlot>(cfg, 2, log_->clone(cfg.type + ":" + std::to_string(cfg.id)));
  slot->processor = std::move(processor);
  slot->transform = core::RigidTransform(cfg.transform);
  slot->stats.state = TrackerState::Running;
  const auto id = cfg.id;
  on_hub_thread([this, slot, id] {
    hub_slots_.push_back(slot);
    processors_due_ns_ = 0;  // poll it once at once
    emit({core::HubEvent::Kind::TrackerAdded, id, 0});
  });
  slots_[id] = slot;
  log_->info("processor {} '{}' ({}) added", id, slot->config.name, slot->config.type);
}

std::vector<TrackerConfig> Hub::processor_configs() const {
  std::lock_guard lock(control_mutex_);
  std::vector<TrackerConfig> v;
  for (const auto& [id, slot] : slots_)
    if (slot->processor) v.push_back(slot->config);
  return v;
}

std::size_t Hub::add_output(OutputConfig cfg) {
  std::lock_guard lock(control_mutex_);
  validate_output_config(registry_, cfg);
  const auto* type = registry_.outputs.find(cfg.type);
  auto instance = type->create(core::Params(cfg.params), env_);
  if (!instance) throw ConfigError("type", "output type '" + cfg.type + "' returned no instance");
  return add_output_locked(std::move(cfg), std::move(instance));
}

std::size_t Hub::add_output(OutputConfig cfg, std::unique_ptr<core::Output> instance) {
  std::lock_guard lock(control_mutex_);
  if (cfg.name.empty()) cfg.name = cfg.type;
  return add_output_locked(std::move(cfg), std::move(instance));
}

std::size_t Hub::add_output_locked(OutputConfig cfg, std::unique_ptr<core::Output> instance) {
  auto slot = std::make_shared<OutputSlot>();
  slot->output = std::move(instance);
  slot->config = std::move(cfg);
  slot->output->start();
  slot->output->batch_until_flush(true);
  on_hub_thread([this, slot] { hub_outputs_.push_back(slot); });
  outputs_.push_back(slot);
  log_->info("output '{}' ({}) added", slot->config.name, slot->config.type);
  return outputs_.size() - 1;
}

bool Hub::remove_output(std::size_t index) {
  std::shared_ptr<OutputSlot> slot;
  {
    std::lock_guard lock(control_mutex_);
    if (index >= outputs_.size()) return false;
    slot = outputs_[index];
    on_hub_thread([this, slot] {
      slot->output->flush();
      std::erase(hub_outputs_, slot);
    });
    outputs_.erase(outputs_.begin() + static_cast<std::ptrdiff_t>(index));
  }
  slot->output->stop();  // outside the lock, as in stop()
  return true;
}

std::vector<TrackerConfig> Hub::tracker_configs() const {
  std::lock_guard lock(control_mutex_);
  std::vector<TrackerConfig> v;
  for (const auto& [id, slot] : slots_)
    if (!slot->processor) v.push_back(slot->config);
  return v;
}

std::vector<OutputConfig> Hub::output_configs() const {
  std::lock_guard lock(control_mutex_);
  std::vector<OutputConfig> v;
  for (const auto& o : outputs_) v.push_back(o->config);
  return v;
}

bool Hub::has_tracker(core::TrackerId id) const {
  std::lock_guard lock(control_mutex_);
  return slots_.count(id) > 0;
}

nlohmann::json Hub::status() const {
  std::lock_guard lock(control_mutex_);
  nlohmann::json trackers = nlohmann::json::array();
  std::uint32_t skeletons = 0;
  for (const auto& [id, slot] : slots_) {
    const auto& st = slot->stats;
    const auto live = slot->live_skeletons.load();
    skeletons += live;
    const auto last_ns = st.last_frame_ns.load();
    const auto retry_ns = st.next_retry_ns.load();
    nlohmann::json info = nlohmann::json::object();
    {
      std::lock_guard instance_lock(slot->instance_mutex);
      if (slot->instance) info = slot->instance->info();
    }
    if (slot->processor) info = slot->processor->info();
    nlohmann::json t = {
        {"id", id},
        {"type", slot->config.type},
        {"kind", slot->processor ? "processor" : "tracker"},
        {"name", slot->config.name},
        {"enabled", slot->config.enabled},
        {"state", std::string(core::name(st.state.load()))},
        {"fps", slot->fps.load()},
        {"frames", st.frames.load()},
        {"malformed", st.malformed.load()},
        {"dropped", st.dropped.load()},
        {"gaps", st.gaps.load()},
        {"skeletons_rejected", st.skeletons_rejected.load()},
        {"skeletons", live},
        {"last_frame_age_s", last_ns ? (core::now_ns() - last_ns) * 1e-9 : -1.0},
        {"last_error", st.last_error.get()},
        {"attempt", st.attempt.load()},
        {"restarts", st.restarts.load()},
        {"next_retry_s", retry_ns ? nlohmann::json(std::max<std::int64_t>(retry_ns - core::now_ns(), 0) * 1e-9)
                                  : nlohmann::json(nullptr)},
        {"transform", transform_json(slot->config.transform)},
        {"info", std::move(info)},
    };
    trackers.push_back(std::move(t));
  }
  nlohmann::json outputs = nlohmann::json::array();
  for (std::size_t i = 0; i < outputs_.size(); ++i) {
    const auto& o = outputs_[i];
    outputs.push_back({{"index", i},
                       {"type", o->config.type},
                       {"name", o->config.name},
                       {"errors", o->errors.load()},
                       {"status", o->output->status()}});
  }
  return {{"running", running_.load()},
          {"uptime_s", running_ ? (core::now_ns() - started_ns_) * 1e-9 : 0.0},
          {"frames", frames_processed_.load()},
          {"skeletons", skeletons},
          {"skeleton_rate", output_skeleton_rate_.load()},
          {"latency_us",
           {{"p50", latency_.percentile(0.5) / 1000.0},
            {"p99", latency_.percentile(0.99) / 1000.0},
            {"p999", latency_.percentile(0.999) / 1000.0}}},
          {"trackers", trackers},
          {"outputs", outputs}};
}

std::shared_ptr<Hub::TrackerSlot> Hub::find(core::TrackerId id) const {
  auto it = slots_.find(id);
  return it == slots_.end() ? nullptr : it->second;
}

void Hub::start_slot(TrackerSlot& slot, std::unique_ptr<core::Tracker> instance, std::string pending_error,
                     std::string pending_key) {
  {
    std::lock_guard instance_lock(slot.instance_mutex);
    slot.instance = std::move(instance);
  }
  slot.has_run = true;
  slot.autostart = true;
  slot.stats.state = pending_error.empty() ? TrackerState::Running : TrackerState::Retrying;
  slot.stats.last_error.set(pending_error);
  slot.stats.attempt = 0;
  slot.stats.restarts = 0;
  slot.stats.next_retry_ns = 0;
  TrackerSlot* s = &slot;
  slot.thread = std::jthread([this, s, error = std::move(pending_error), key = std::move(pending_key)](
                                 std::stop_token st) mutable { run_slot(*s, st, std::move(error), std::move(key)); });
}

void Hub::run_slot(TrackerSlot& s, std::stop_token st, std::string error, std::string key) {
  name_thread("mh-t" + std::to_string(s.config.id) + "-" + s.config.type);
  const RetryPolicy& policy = options_.retry;
  core::TrackerStats& stats = s.stats;
  double backoff_s = policy.initial_s;
  bool failed = !error.empty();
  while (!st.stop_requested()) {
    if (failed) {
      const std::uint32_t attempt = stats.attempt.fetch_add(1) + 1;
      const std::int64_t due = core::now_ns() + core::seconds_to_ns(backoff_s);
      stats.last_error.set(error);
      stats.next_retry_ns = due;
      stats.state = TrackerState::Retrying;
      s.log->error("tracker {} '{}'{}: {}; retry {} in {:.1f} s (the other trackers run on)", s.config.id,
                   s.config.name, key.empty() ? std::string() : ", key '" + key + "'", error, attempt, backoff_s);
      backoff_s = std::min(backoff_s * 2, policy.max_s);
      {
        // Wakes at once on a stop request: stopping never waits out a backoff.
        std::unique_lock lock(s.retry_mutex);
        s.retry_cv.wait_until(lock, st, core::to_time_point(due), [] { return false; });
      }
      stats.next_retry_ns = 0;
      if (st.stop_requested()) break;
      stats.restarts.fetch_add(1);
      failed = false;
    }
    core::Tracker* t = nullptr;
    {
      std::lock_guard instance_lock(s.instance_mutex);
      t = s.instance.get();
    }
    if (!t) {
      try {
        auto fresh = create_tracker(s.config);
        std::lock_guard instance_lock(s.instance_mutex);
        s.instance = std::move(fresh);
        t = s.instance.get();
      } catch (const core::UnavailableError& e) {
        error = e.what();
        key = e.key();
        failed = true;
        continue;
      } catch (const ConfigError& e) {
        // Permanent (its file vanished, a value no longer valid): retrying cannot help.
        stats.last_error.set(e.key().empty() ? std::string(e.what()) : e.key() + ": " + e.what());
        stats.state = TrackerState::Failed;
        s.log->error("failed: {}", stats.last_error.get());
        waker_.notify();
        return;
      } catch (const std::exception& e) {
        error = e.what();
        key.clear();
        failed = true;
        continue;
      }
    }
    stats.state = TrackerState::Running;
    const std::int64_t started_ns = core::now_ns();
    try {
      core::TrackerContext ctx(s.config.id, st, s.ring, waker_, stats, s.log);
      ctx.set_event_loop(&net_loop_, options_.network_thread == NetworkThread::Hub);
      t->run(ctx);
      stats.state = st.stop_requested() ? TrackerState::Stopped : TrackerState::Finished;
      if (!st.stop_requested()) s.log->info("finished");
      waker_.notify();
      return;
    } catch (const core::UnavailableError& e) {
      error = e.what();
      key = e.key();
    } catch (const std::exception& e) {
      error = e.what();
      key.clear();
    }
    failed = true;
    if (core::now_ns() - started_ns >= core::seconds_to_ns(policy.reset_after_s)) {
      // It ran fine for a while: this is a new failure, not the same one again.
      stats.attempt = 0;
      backoff_s = policy.initial_s;
    }
    // The retry gets a fresh instance, so no state leaks across runs; the old one goes
    // first, so its socket or device is released before the new one asks for it.
    std::unique_ptr<core::Tracker> old;
    {
      std::lock_guard instance_lock(s.instance_mutex);
      old = std::move(s.instance);
    }
    old.reset();
  }
  stats.next_retry_ns = 0;
  stats.state = TrackerState::Stopped;
  waker_.notify();
}

void Hub::stop_slot(TrackerSlot& slot) {
  if (!slot.thread.joinable()) return;
  slot.thread.request_stop();
  slot.thread.join();
}

void Hub::on_hub_thread(Command cmd) {
  if (!running_) {
    cmd();
    return;
  }
  std::promise<void> done;
  auto fut = done.get_future();
  {
    std::lock_guard lock(command_mutex_);
    commands_.push_back([&cmd, &done] {
      cmd();
      done.set_value();
    });
    commands_pending_.store(true, std::memory_order_release);
  }
  waker_.notify();
  fut.wait();
}

void Hub::run_commands() {
  std::vector<Command> cmds;
  {
    std::lock_guard lock(command_mutex_);
    cmds.swap(commands_);
    commands_pending_.store(false, std::memory_order_relaxed);
  }
  for (auto& c : cmds) c();
}

void Hub::emit(const core::HubEvent& e) {
  for (auto& o : hub_outputs_) o->output->on_event(e);
  if (event_observer_) event_observer_(e);
}

bool Hub::drain_rings(bool flush) {
  bool busy = false;
  for (auto& sp : hub_slots_) {
    TrackerSlot& slot = *sp;
    // Bounded per pass so one flooding tracker cannot starve the others.
    for (std::size_t n = 0; n < slot.ring.capacity(); ++n) {
      core::Frame* f = slot.ring.front();
      if (!f) break;
      if (slot.enabled.load(std::memory_order_relaxed)) {
        for (auto& o : hub_outputs_) o->output->on_raw_frame(*f);
        process(slot, *f, core::now_ns(), false);
      }
      slot.ring.pop();
      busy = true;
    }
  }
  if (flush) flush_outputs();
  return busy;
}

void Hub::flush_outputs() {
  if (!outputs_dirty_) return;
  outputs_dirty_ = false;
  for (auto& o : hub_outputs_) {
    try {
      o->output->flush();
    } catch (const std::exception&) {
      o->errors.fetch_add(1, std::memory_order_relaxed);
    }
  }
  const std::int64_t sent = core::now_ns();
  for (std::size_t i = 0; i < unflushed_; ++i) latency_.record(sent - unflushed_receive_ns_[i]);
  unflushed_ = 0;
}

void Hub::hub_loop(std::stop_token st) {
  const std::int64_t timeout_ns = core::seconds_to_ns(options_.skeleton_timeout_s);
  const bool serves_network = options_.network_thread == NetworkThread::Hub;
  // What a UDP tracker published from the loop is processed and sent before the loop
  // serves the next socket: one wake-up per burst, and no skeleton waits for the others.
  if (serves_network) {
    net_loop_.claim_thread();
    // What a socket brought is sent right after it, unless many sockets were readable at
    // once: then every kFlushEverySources of them share one sendmmsg (100 ports readable
    // together: 13 sends instead of 100, and the first datagram waits for 8 sockets' work
    // at most, not the whole pass).
    net_loop_.set_after_dispatch([this] {
      const std::size_t ready = net_loop_.ready_in_pass(), done = net_loop_.dispatched_in_pass();
      const bool flush = ready <= kFlushEverySources || done % kFlushEverySources == 0 || done >= ready;
      drained_in_loop_ |= drain_rings(flush);
    });
  }
  while (!st.stop_requested()) {
    if (commands_pending_.load(std::memory_order_acquire)) run_commands();

    // Frames the network loop already processed count for the processors (a fusion group
    // answers in the same pass) but need no second look at the rings.
    const bool more = drain_rings();
    const bool busy = more || drained_in_loop_;
    drained_in_loop_ = false;

    std::int64_t now = core::now_ns();
    std::int64_t next = now + kMaxIdleWaitNs;
    if (busy || now >= processors_due_ns_) {
      poll_processors(now, next);
      flush_outputs();
      now = core::now_ns();
    } else if (processors_due_ns_ < next) {
      next = processors_due_ns_;
    }
    for (auto& sp : hub_slots_) expire(*sp, now - timeout_ns, next);

    if (now - rate_window_start_ns_ >= kRateWindowNs) {
      const double dt = (now - rate_window_start_ns_) * 1e-9;
      for (auto& sp : hub_slots_) {
        const auto frames = sp->stats.frames.load(std::memory_order_relaxed);
        sp->fps = (frames - sp->frames_at_window_start) / dt;
        sp->frames_at_window_start = frames;
      }
      const auto sk = skeletons_out_.load(std::memory_order_relaxed);
      output_skeleton_rate_ = (sk - skeletons_at_window_start_) / dt;
      skeletons_at_window_start_ = sk;
      rate_window_start_ns_ = now;
    }

    // Sleeps in the network loop (sockets, source timers and the waker) or on the waker.
    if (serves_network) {
      net_loop_.run_once(more ? now : next);
      flush_outputs();
    }
    else if (!busy) waker_.wait_for(std::chrono::nanoseconds(std::max<std::int64_t>(next - now, 0)));
  }
  if (serves_network) net_loop_.close();
}

void Hub::poll_processors(std::int64_t now, std::int64_t& next) {
  processors_due_ns_ = INT64_MAX;
  for (auto& sp : hub_slots_) {
    TrackerSlot& slot = *sp;
    if (!slot.processor) continue;
    std::int64_t due = INT64_MAX;
    const std::size_t n = slot.processor->poll(now, processor_frames_, due);
    if (due < processors_due_ns_) processors_due_ns_ = due;
    for (std::size_t i = 0; i < n && i < processor_frames_.size(); ++i) {
      core::Frame& f = processor_frames_[i];
      f.tracker_id = slot.config.id;
      if (f.receive_time_ns == 0) f.receive_time_ns = now;
      slot.stats.frames.fetch_add(1, std::memory_order_relaxed);
      slot.stats.last_frame_ns.store(now, std::memory_order_relaxed);
      if (slot.enabled.load(std::memory_order_relaxed)) process(slot, f, core::now_ns(), true);
    }
  }
  if (processors_due_ns_ < next) next = processors_due_ns_;
}

void Hub::process(TrackerSlot& slot, core::Frame& frame, std::int64_t now, bool from_processor) {
  const auto tracker = slot.config.id;
  std::uint8_t kept = 0;
  for (std::uint8_t i = 0; i < frame.skeleton_count; ++i) {
    core::Skeleton& s = frame.skeletons[i];
    bool appeared = false;
    const auto id = slot.ids.lookup_or_assign(s.source_id, now, appeared);
    if (!id) {
      slot.stats.skeletons_rejected.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    s.id = *id;
    if (!slot.transform.is_identity()) slot.transform.apply(s);
    // After the transform (a non-uniform scale bends bones) and for fused output too: every
    // consumer gets rotations that point along the bones they are sent with.
    core::align_rotations_to_bones(s);
    slot.floor.update(s, now);
    if (s.posture == core::Posture::Unknown) s.posture = core::classify_posture(s, slot.floor.floor_y());
    if (appeared) emit({core::HubEvent::Kind::SkeletonAppeared, tracker, *id});
    if (kept != i) frame.skeletons[kept] = s;
    ++kept;
  }
  frame.skeleton_count = kept;
  slot.live_skeletons.store(static_cast<std::uint32_t>(slot.ids.live_count()), std::memory_order_relaxed);

  for (auto& o : hub_outputs_) {
    try {
      o->output->on_frame(frame);
    } catch (const std::exception&) {
      // Outputs should not throw; if one does, it is counted and the others still get the frame.
      o->errors.fetch_add(1, std::memory_order_relaxed);
    }
  }
  outputs_dirty_ = true;
  // Latency counts to the send, which an output may defer to flush(): recorded there.
  unflushed_receive_ns_[unflushed_++] = frame.receive_time_ns;
  if (unflushed_ == unflushed_receive_ns_.size()) flush_outputs();
  if (!from_processor)
    for (auto& sp : hub_slots_)
      if (sp->processor) sp->processor->on_frame(frame);
  frames_processed_.fetch_add(1, std::memory_order_relaxed);
  skeletons_out_.fetch_add(kept, std::memory_order_relaxed);
}

void Hub::expire(TrackerSlot& slot, std::int64_t deadline, std::int64_t& next) {
  const auto tracker = slot.config.id;
  const std::int64_t oldest = slot.ids.expire(
      deadline, [&](std::uint16_t sk) { emit({core::HubEvent::Kind::SkeletonLost, tracker, sk}); });
  if (oldest != INT64_MAX) {
    const std::int64_t due = oldest + core::seconds_to_ns(options_.skeleton_timeout_s) + 1;
    if (due < next) next = due;
  }
  slot.live_skeletons.store(static_cast<std::uint32_t>(slot.ids.live_count()), std::memory_order_relaxed);
}

}  // namespace mh::hub
