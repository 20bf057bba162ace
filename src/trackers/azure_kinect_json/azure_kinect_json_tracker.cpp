#include "trackers/azure_kinect_json/azure_kinect_json_tracker.hpp"

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <memory>
#include <set>

#include "core/playback_clock.hpp"
#include "core/registry.hpp"
#include "trackers/azure_kinect/k4abt_convert.hpp"
#include "trackers/azure_kinect_json/k4abt_json.hpp"

namespace mh::trackers::azure_kinect_json {

namespace {

using core::ConfigError;
using core::ParamSpec;
using core::ParamType;
using nlohmann::json;

std::vector<ParamSpec> param_specs() {
  return {
      {.key = "file", .type = ParamType::Path,
       .description = "k4abt offline_processor JSON file; relative paths resolve against the config file's "
                      "directory, then the data directory",
       .required = true},
      {.key = "loop", .type = ParamType::Bool, .default_value = true,
       .description = "start again after the last frame; otherwise the tracker finishes"},
      {.key = "speed", .type = ParamType::Double, .default_value = 1.0, .description = "playback speed factor",
       .min = core::kMinPlaybackSpeed, .max = core::kMaxPlaybackSpeed},
      {.key = "start_time", .type = ParamType::Double, .default_value = 0.0,
       .description = "position to start from, after the first frame's timestamp", .unit = "s", .min = 0.0},
      {.key = "max_file_mb", .type = ParamType::Int, .default_value = 64,
       .description = "largest file accepted (parsing takes about 10x its size in memory)", .unit = "MB", .min = 1.0,
       .max = 4096.0},
  };
}

// The tracker is its own playback timeline: frame k at its timestamp minus the first's.
class AzureKinectJsonTracker final : public core::Tracker, private core::PlaybackSource {
 public:
  AzureKinectJsonTracker(const core::Params& params, const core::FactoryEnv& env) {
    // Absolute, else against the config file's directory, then the data directory.
    path_ = core::resolve_input_file(params.get<std::string>("file"), env, "k4abt JSON file");
    LoadLimits limits;
    limits.max_file_bytes = static_cast<std::uint64_t>(params.get<int>("max_file_mb")) << 20;
    limits.max_bodies = core::kMaxSkeletonsPerFrame;
    K4abtRecording rec;
    try {
      rec = load_k4abt_json(path_, limits);
    } catch (const K4abtJsonError& e) {
      throw ConfigError("file", e.what());
    }
    sdk_version_ = rec.sdk_version;
    source_file_ = rec.source_file;
    has_confidence_ = rec.has_confidence;
    malformed_ = rec.malformed_frames;
    malformed_reasons_ = rec.malformed_reasons;

    std::set<std::uint64_t> ids;
    for (const auto& f : rec.frames) {
      frames_.push_back({f.frame_id, static_cast<std::uint32_t>(skeletons_.size()),
                         static_cast<std::uint8_t>(f.bodies.size())});
      times_ns_.push_back(f.timestamp_usec * 1000);
      for (const auto& b : f.bodies) {
        core::Skeleton s;
        azure_kinect::to_hub(b, s);
        skeletons_.push_back(s);
        ids.insert(b.id);
      }
      bodies_max_ = std::max(bodies_max_, f.bodies.size());
    }
    body_ids_ = ids.size();
    if (!ids.empty()) {
      min_id_ = *ids.begin();
      max_id_ = *ids.rbegin();
    }
    // Loop gap: the typical frame interval (the median, robust to dropped frames).
    if (times_ns_.size() >= 2) {
      std::vector<std::int64_t> d;
      for (std::size_t i = 1; i < times_ns_.size(); ++i) d.push_back(times_ns_[i] - times_ns_[i - 1]);
      std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
      frame_ns_ = d[d.size() / 2];
    }
    duration_s_ = static_cast<double>(times_ns_.back() - times_ns_.front() + frame_ns_) * 1e-9;

    const double start = params.get<double>("start_time");
    if (start >= duration_s_)
      throw ConfigError("start_time", "start_time " + std::to_string(start) + " s is beyond the end of '" + path_ +
                                          "' (" + std::to_string(duration_s_) + " s)");
    core::PlaybackSettings ps;
    ps.loop = params.get<bool>("loop");
    ps.speed = params.get<double>("speed");
    ps.position_s = start;  // its frame is shown at once, the next follows at its own time
    clock_ = std::make_unique<core::PlaybackClock>(ps, 0.0, duration_s_);
  }

  void run(core::TrackerContext& ctx) override {
    if (malformed_ > 0 && !malformed_reported_.exchange(true)) {
      ctx.stats().malformed.fetch_add(malformed_, std::memory_order_relaxed);
      ctx.log().warn("{}: skipped {} malformed frame(s); first: {}", path_, malformed_, malformed_reasons_.front());
    }
    core::run_playback(ctx, *clock_, *this);
  }

  json info() const override {
    const core::PlaybackClock::Now now = clock_->now(core::now_ns());
    const std::size_t frame = core::frame_at(*this, now.time_s);
    json j = {{"file", path_},
              {"frames", frames_.size()},
              {"frame_interval", interval_s()},
              {"frame", frame},
              {"position", time_s(frame)},
              {"loops", now.laps},
              {"playback", core::playback_status(*clock_)},
              {"k4abt_sdk_version", sdk_version_},
              {"source_file", source_file_},
              {"confidence", has_confidence_ ? "from file" : "absent (MEDIUM assumed)"},
              {"bodies_max", bodies_max_},
              {"body_ids", body_ids_},
              {"body_id_min", min_id_},
              {"body_id_max", max_id_},
              {"malformed_frames", malformed_}};
    if (!malformed_reasons_.empty()) j["malformed_first"] = malformed_reasons_.front();
    return j;
  }

  bool command(const std::string& name, const json& args, std::string& error) override {
    return core::apply_playback_command(*clock_, name, args, this, error);
  }

 private:
  struct PlayFrame {
    std::uint64_t frame_id;
    std::uint32_t first;  // index into skeletons_
    std::uint8_t count;
  };

  // core::PlaybackSource
  std::size_t count() const override { return frames_.size(); }
  double time_s(std::size_t k) const override { return static_cast<double>(times_ns_[k] - times_ns_.front()) * 1e-9; }
  double interval_s() const override { return static_cast<double>(frame_ns_) * 1e-9; }

  void publish(core::TrackerContext& ctx, std::size_t k) override {
    core::Frame* f = ctx.begin_frame();
    if (!f) return;  // hub behind: counted as dropped by the context
    const PlayFrame& pf = frames_[k];
    f->sequence = pf.frame_id;
    f->source_time_ns = times_ns_[k];
    for (std::uint8_t i = 0; i < pf.count; ++i) {
      core::Skeleton* s = f->add_skeleton();
      if (!s) break;
      *s = skeletons_[pf.first + i];
    }
    ctx.publish();
  }

  // Immutable after construction.
  std::string path_, sdk_version_, source_file_;
  std::vector<PlayFrame> frames_;
  std::vector<std::int64_t> times_ns_;
  std::vector<core::Skeleton> skeletons_;
  std::int64_t frame_ns_ = 33'333'333;  // 30 fps until the file says otherwise
  double duration_s_ = 0;
  bool has_confidence_ = false;
  std::size_t malformed_ = 0, bodies_max_ = 0, body_ids_ = 0;
  std::uint64_t min_id_ = 0, max_id_ = 0;
  std::vector<std::string> malformed_reasons_;

  // Shared between command()/info() (any thread) and run(): lock-free for run().
  std::unique_ptr<core::PlaybackClock> clock_;
  std::atomic<bool> malformed_reported_{false};
};

}  // namespace

core::TrackerType tracker_type() {
  return {"azure-kinect-json", "Azure Kinect body tracking JSON",
          "Plays the JSON written by Microsoft's k4abt offline_processor (bodies, 32 joints in mm, orientations, "
          "timestamps) as a live Azure Kinect source with the recording's own timing",
          param_specs(),
          [](const core::Params& p, const core::FactoryEnv& env) -> std::unique_ptr<core::Tracker> {
            return std::make_unique<AzureKinectJsonTracker>(p, env);
          }};
}

}  // namespace mh::trackers::azure_kinect_json

void mh_register_tracker_azure_kinect_json(mh::core::Registry& r) {
  auto type = mh::trackers::azure_kinect_json::tracker_type();
  // Recorded k4abt output: the live tracker's depth-camera accuracy.
  type.accuracy = mh::trackers::azure_kinect::k4abt_accuracy();
  r.trackers.add(std::move(type));
}
