#include "trackers/take/take_tracker.hpp"

#include <atomic>
#include <filesystem>

#include "core/playback_clock.hpp"
#include "core/registry.hpp"
#include "record/playback.hpp"

namespace mh::trackers::take {

using core::ParamSpec;
using core::ParamType;
using record::FrameKind;

namespace {

std::vector<ParamSpec> param_specs() {
  return {
      {.key = "file", .type = ParamType::Path, .description = "Take file (.mhtake) or original MotionHub recording (.mmh)",
       .required = true},
      {.key = "tracker", .type = ParamType::Int, .default_value = -1,
       .description = "Recorded tracker id to replay; -1 = the same id as this tracker (ignored for .mmh files)",
       .min = -1, .max = 65535},
      {.key = "kind", .type = ParamType::String, .default_value = "raw",
       .description = "\"raw\": frames as the tracker sent them (re-run calibration and fusion); \"output\": the "
                      "hub's recorded output (hub space; give this tracker an identity transform)",
       .choices = {"raw", "output"}},
      {.key = "speed", .type = ParamType::Double, .default_value = 1.0, .description = "Playback speed factor",
       .min = core::kMinPlaybackSpeed, .max = core::kMaxPlaybackSpeed},
      {.key = "loop", .type = ParamType::Bool, .default_value = false, .description = "Start again after the range end"},
      {.key = "start", .type = ParamType::Double, .default_value = 0.0,
       .description = "Range start, seconds from the take start (0 = the first frame)", .unit = "s", .min = 0},
      {.key = "end", .type = ParamType::Double, .default_value = 0.0,
       .description = "Range end, seconds from the take start (0 = the end of the take)", .unit = "s", .min = 0},
      {.key = "paused", .type = ParamType::Bool, .default_value = false,
       .description = "Start paused (on the range start's frame); send \"resume\" to play"},
  };
}

class TakeTracker : public core::Tracker {
 public:
  TakeTracker(std::shared_ptr<record::PlaybackSession> session, int tracker, FrameKind kind, std::string file)
      : session_(std::move(session)), tracker_(tracker), kind_(kind), file_(std::move(file)) {}

  void run(core::TrackerContext& ctx) override {
    const core::TrackerId id = tracker_ >= 0 ? static_cast<core::TrackerId>(tracker_) : ctx.tracker_id();
    const record::Stream* stream = session_->stream(id);
    if (!stream) throw std::runtime_error(file_ + ": the take has no " + std::string(record::name(kind_)) +
                                          " frames of tracker " + std::to_string(id));
    stream_.store(stream, std::memory_order_release);
    StreamPlayback source(*stream, this);
    core::run_playback(ctx, session_->clock(), source);
  }

  nlohmann::json info() const override {
    const auto& ti = session_->info();
    const record::Stream* s = stream_.load(std::memory_order_acquire);
    nlohmann::json j = {{"file", file_},
                        {"format", ti.format},
                        {"kind", std::string(record::name(kind_))},
                        {"playback", core::playback_status(session_->clock())},
                        {"published", published_.load(std::memory_order_relaxed)}};
    if (s) j["frames"] = s->frames.size();
    if (ti.recovered()) j["recovered"] = ti.recovery_note();
    return j;
  }

  // Any take tracker of the file may take the command: the clock is the session's. A frame
  // index is this tracker's (its stream's, before run(): the configured tracker's, else the
  // first tracker's for a legacy file).
  bool command(const std::string& name, const nlohmann::json& args, std::string& error) override {
    const record::Stream* s = stream_.load(std::memory_order_acquire);
    if (!s) s = session_->stream(tracker_ >= 0 ? static_cast<core::TrackerId>(tracker_) : 0);
    if (!s) return core::apply_playback_command(session_->clock(), name, args, nullptr, error);
    const StreamPlayback frames(*s, nullptr);
    return core::apply_playback_command(session_->clock(), name, args, &frames, error);
  }

 private:
  // One recorded stream as the playback loop's timeline; publishes through `owner` (nullptr
  // when it only resolves frame indexes for a command).
  class StreamPlayback final : public core::PlaybackSource {
   public:
    StreamPlayback(const record::Stream& s, TakeTracker* owner)
        : stream_(s), interval_s_(owner ? s.frame_interval_s() : 0), owner_(owner) {}
    std::size_t count() const override { return stream_.frames.size(); }
    double time_s(std::size_t i) const override { return stream_.frames[i].time_s; }
    double interval_s() const override { return interval_s_; }
    void publish(core::TrackerContext& ctx, std::size_t i) override { owner_->publish(ctx, stream_, i); }

   private:
    const record::Stream& stream_;
    double interval_s_;  // computed once: frame_interval_s() sorts
    TakeTracker* owner_;
  };

  void publish(core::TrackerContext& ctx, const record::Stream& s, std::size_t i) {
    core::Frame* f = ctx.begin_frame();
    if (!f) return;  // hub behind: counted as dropped by the context
    const auto& sf = s.frames[i];
    f->sequence = sf.sequence;
    f->source_time_ns = sf.source_time_ns;
    for (std::size_t k = 0; k < sf.skeleton_count; ++k) {
      core::Skeleton* out = f->add_skeleton();
      if (!out) break;
      *out = s.skeletons[sf.first_skeleton + k];
      // Output frames carry hub ids; they become the source ids of the replay.
      if (kind_ == FrameKind::Output) out->source_id = out->id;
      out->id = 0;
    }
    ctx.publish();
    published_.store(published_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }

  std::shared_ptr<record::PlaybackSession> session_;
  int tracker_;
  FrameKind kind_;
  std::string file_;
  std::atomic<const record::Stream*> stream_{nullptr};
  std::atomic<std::uint64_t> published_{0};
};

std::unique_ptr<core::Tracker> create(const core::Params& p, const core::FactoryEnv& env) {
  // Relative to the config file's directory; a directory or device is refused by name.
  const std::filesystem::path file(core::resolve_input_file(p.get<std::string>("file"), env, "take file (.mhtake or .mmh)",
                                                            /*search_data_dir=*/false));
  const FrameKind kind = p.get<std::string>("kind") == "output" ? FrameKind::Output : FrameKind::Raw;
  core::PlaybackSettings cs;
  cs.speed = p.get<double>("speed");
  cs.loop = p.get<bool>("loop");
  cs.range_start_s = p.get<double>("start") > 0 ? p.get<double>("start") : -1;
  cs.range_end_s = p.get<double>("end") > 0 ? p.get<double>("end") : -1;
  cs.start_paused = p.get<bool>("paused");
  if (cs.range_end_s > 0 && cs.range_start_s > 0 && cs.range_end_s <= cs.range_start_s)
    throw core::ConfigError("end", "range end must be after the range start");
  std::shared_ptr<record::PlaybackSession> session;
  try {
    session = record::PlaybackSession::open(file.string(), kind, cs);
  } catch (const std::exception& e) {
    throw core::ConfigError("file", e.what());
  }
  const int tracker = p.get<int>("tracker");
  if (tracker >= 0 && !session->stream(static_cast<core::TrackerId>(tracker))) {
    std::string have;
    for (const auto& s : session->info().streams)
      if (s.kind == kind) have += (have.empty() ? "" : ", ") + std::to_string(s.tracker_id);
    throw core::ConfigError("tracker", file.string() + " has no " + std::string(record::name(kind)) +
                                           " frames of tracker " + std::to_string(tracker) +
                                           (have.empty() ? " (it has none of this kind)" : " (it has: " + have + ")"));
  }
  return std::make_unique<TakeTracker>(std::move(session), tracker, kind, file.string());
}

}  // namespace

core::TrackerType tracker_type() {
  return {.id = "take",
          .name = "Take playback",
          .description = "Replays a recorded take (.mhtake) or an original MotionHub .mmh recording with its timing; "
                         "pause, seek, speed, loop and range, shared by every tracker playing the same file",
          .params = param_specs(),
          .create = create};
}

}  // namespace mh::trackers::take

void mh_register_tracker_take(mh::core::Registry& r) {
  auto type = mh::trackers::take::tracker_type();
  // Replays whatever trackers were recorded, under the type "take": neutral weight (a group
  // fusing a replayed tracker sets member_types to the recorded type for its profile).
  type.accuracy = mh::core::AccuracyProfile::neutral();
  r.trackers.add(std::move(type));
}
