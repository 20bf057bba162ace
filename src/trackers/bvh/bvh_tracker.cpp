#include "trackers/bvh/bvh_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>

#include "core/playback_clock.hpp"
#include "core/registry.hpp"
#include "trackers/bvh/bvh_mapping.hpp"
#include "trackers/bvh/bvh_parser.hpp"
#include "trackers/bvh/bvh_pose.hpp"

namespace mh::trackers::bvh {

namespace {

using core::ConfigError;
using core::ParamSpec;
using core::ParamType;
using nlohmann::json;

std::vector<ParamSpec> param_specs() {
  // "auto" plus the ids of the former per-convention tables, still accepted in configs.
  std::vector<std::string> tables = {"auto", "cmu", "mixamo", "common", "k4abt", "optitrack"};
  return {
      {.key = "file", .type = ParamType::Path,
       .description = "BVH file to play; relative paths resolve against the config file's directory, then the "
                      "data directory",
       .required = true},
      {.key = "scale", .type = ParamType::Double, .default_value = 0.0,
       .description = "metres per file unit; 0 = guess from the figure's height (m, cm, mm, inches, CMU units), "
                      "else 0.01",
       .unit = "m", .min = 0.0, .max = 1000.0},
      {.key = "loop", .type = ParamType::Bool, .default_value = true,
       .description = "start again after the last frame; otherwise the tracker finishes"},
      {.key = "speed", .type = ParamType::Double, .default_value = 1.0, .description = "playback speed factor",
       .min = core::kMinPlaybackSpeed, .max = core::kMaxPlaybackSpeed},
      {.key = "start_time", .type = ParamType::Double, .default_value = 0.0,
       .description = "position in the file to start playing from", .unit = "s", .min = 0.0},
      {.key = "mapping", .type = ParamType::StringMap, .default_value = json::object(),
       .description = "BVH joint name -> hub joint name (e.g. {\"LeftWrist\" = \"HAND_L\"}, or \"NONE\" to ignore a "
                      "joint); overrides the naming table"},
      {.key = "mapping_table", .type = ParamType::String, .default_value = "auto",
       .description = "joint naming: auto reads any convention (CMU, Mixamo, HumanIK, Biovision, Biped, Blender, "
                      "Unity, Unreal, Xsens, SMPL, Daz, ...) from names and hierarchy; the former table ids are "
                      "accepted and mean auto",
       .choices = tables},
      {.key = "rest_pose", .type = ParamType::String, .default_value = "auto",
       .description = "reference for T-pose correction: auto = the file's zero pose when it is a standing figure "
                      "(T- or A-pose, any facing), else its most T-pose-like frame; zero = always the zero pose; "
                      "first-frame = frame 0",
       .choices = {"auto", "zero", "first-frame"}},
      {.key = "up_axis", .type = ParamType::String, .default_value = "y",
       .description = "the file's up axis (right-handed)", .choices = {"y", "z"}},
      {.key = "skeleton_id", .type = ParamType::Int, .default_value = 0,
       .description = "source body id of the played skeleton", .min = 0.0, .max = 4294967295.0},
  };
}

}  // namespace

json mapping_json(const BvhMotion& m, const JointMapping& map, const SkeletonBuilder& b) {
  json mapping = json::object();
  for (std::size_t j = 0; j < core::kJointCount; ++j) mapping[std::string(core::kJoints[j].name)] = b.derivation()[j];
  json unused = json::array();
  for (int i = 0; i < static_cast<int>(m.joints.size()); ++i)
    if (std::find(map.bvh.begin(), map.bvh.end(), i) == map.bvh.end()) unused.push_back(m.joints[i].name);
  return {{"mapping", mapping},
          {"table", map.table},
          {"naming", convention_name(map.table)},
          {"joints_mapped", map.mapped()},
          {"unused_joints", unused}};
}

namespace {

// The tracker is its own playback timeline: frame k at k * frame_time.
class BvhTracker final : public core::Tracker, private core::PlaybackSource {
 public:
  BvhTracker(const core::Params& params, const core::FactoryEnv& env) {
    // Absolute, else against the config file's directory, then the data directory; a
    // directory or device is refused by name ("'/etc' is a directory, expected a BVH file").
    path_ = core::resolve_input_file(params.get<std::string>("file"), env, "BVH file");
    try {
      motion_ = std::make_unique<BvhMotion>(load_file(path_));
    } catch (const BvhError& e) {
      throw ConfigError("file", e.what());
    }
    if (motion_->frame_count == 0) throw ConfigError("file", path_ + ": the file has no frames");

    const auto user = params.get<std::map<std::string, std::string>>("mapping");
    mapping_ = build_mapping(*motion_, params.get<std::string>("mapping_table"), user);

    PoseOptions opt;
    opt.up = params.get<std::string>("up_axis") == "z" ? UpAxis::Z : UpAxis::Y;
    const std::string rest = params.get<std::string>("rest_pose");
    opt.rest = rest == "first-frame" ? RestPose::FirstFrame : rest == "zero" ? RestPose::Zero : RestPose::Auto;
    // The units are guessed from the reference pose: a file whose zero pose is no standing
    // figure (its rest pose in the rotation channels) is measured in that frame instead.
    const RestChoice rest_choice = choose_rest(*motion_, mapping_, opt);
    if (rest_choice.frame >= 0) {
      opt.rest = RestPose::Frame;
      opt.rest_frame = static_cast<std::size_t>(rest_choice.frame);
    }
    const double height = rest_height(*motion_, opt.up, rest_choice.frame);
    const double scale = params.get<double>("scale");
    if (scale > 0) {
      opt.scale = scale;
      scale_source_ = "configured";
    } else {
      const ScaleGuess g = guess_scale(height);
      opt.scale = g.scale;
      scale_source_ = "auto: " + g.unit;
      if (!g.recognised)
        warnings_.push_back("cannot tell the units of '" + path_ + "' from its rest height " + std::to_string(height) +
                            "; assuming centimetres (set 'scale' to override)");
    }
    scale_ = opt.scale;
    builder_ = std::make_unique<SkeletonBuilder>(*motion_, mapping_, opt);
    rest_pose_ = rest + ": " + rest_choice.description;
    if (!rest_choice.upright)
      warnings_.push_back(path_ + ": the figure stands upright in no frame with up_axis = \"" +
                          params.get<std::string>("up_axis") + "\"; is the file " +
                          (opt.up == UpAxis::Y ? "Z-up (set up_axis = \"z\")" : "Y-up (set up_axis = \"y\")") +
                          "? Rotations are relative to frame " + std::to_string(rest_choice.frame));
    for (auto& w : mapping_warnings(mapping_)) warnings_.push_back(path_ + ": " + w);
    mapping_json_ = mapping_json(*motion_, mapping_, *builder_);

    frame_time_ = motion_->frame_time;
    const double start = params.get<double>("start_time");
    const auto start_frame = static_cast<std::int64_t>(std::floor(start / motion_->frame_time + 1e-6));
    if (start_frame >= static_cast<std::int64_t>(motion_->frame_count))
      throw ConfigError("start_time", "start_time " + std::to_string(start) + " s is beyond the end of '" + path_ +
                                          "' (" + std::to_string(motion_->duration()) + " s)");
    core::PlaybackSettings ps;
    ps.loop = params.get<bool>("loop");
    ps.speed = params.get<double>("speed");
    ps.position_s = time_s(static_cast<std::size_t>(start_frame));  // frame-exact
    clock_ = std::make_unique<core::PlaybackClock>(ps, 0.0, time_s(motion_->frame_count));
    skeleton_id_ = params.get<std::uint64_t>("skeleton_id");

  }

  void run(core::TrackerContext& ctx) override {
    ctx.log().info("{}: {}, {} of 21 hub joints from the file, rest pose {} (motionhub inspect shows the mapping)",
                   path_, mapping_json_["naming"].get<std::string>(), mapping_.mapped(), rest_pose_);
    for (const auto& w : warnings_) ctx.log().warn("{}", w);
    core::run_playback(ctx, *clock_, *this);
  }

  json info() const override {
    const core::PlaybackClock::Now now = clock_->now(core::now_ns());
    const std::size_t frame = core::frame_at(*this, now.time_s);
    json j = {{"file", path_},
              {"frames", motion_->frame_count},
              {"frame_time", motion_->frame_time},
              {"frame", frame},
              {"position", time_s(frame)},
              {"loops", now.laps},
              {"playback", core::playback_status(*clock_)},
              {"scale", scale_},
              {"scale_source", scale_source_},
              {"rest_pose", rest_pose_},
              {"facing_yaw_deg", builder_->facing_yaw_deg()}};
    j.update(mapping_json_);
    if (!warnings_.empty()) {
      std::string all;
      for (const auto& w : warnings_) all += (all.empty() ? "" : "; ") + w;
      j["warning"] = all;
      j["warnings"] = warnings_;
    }
    return j;
  }

  bool command(const std::string& name, const json& args, std::string& error) override {
    return core::apply_playback_command(*clock_, name, args, this, error);
  }

 private:
  // core::PlaybackSource
  std::size_t count() const override { return motion_->frame_count; }
  double time_s(std::size_t frame) const override { return static_cast<double>(frame) * frame_time_; }
  double interval_s() const override { return frame_time_; }
  void publish(core::TrackerContext& ctx, std::size_t frame) override {
    core::Frame* f = ctx.begin_frame();
    if (!f) return;  // hub behind: counted as dropped by the context
    f->sequence = frame;
    f->source_time_ns = static_cast<std::int64_t>(std::llround(time_s(frame) * 1e9));
    core::Skeleton* s = f->add_skeleton();
    s->source_id = skeleton_id_;
    builder_->build(frame, *s);
    ctx.publish();
  }

  // Immutable after construction.
  std::string path_;
  std::unique_ptr<BvhMotion> motion_;
  JointMapping mapping_;
  std::unique_ptr<SkeletonBuilder> builder_;  // used by the run() thread only
  std::string rest_pose_, scale_source_;
  std::vector<std::string> warnings_;  // units guess and unmapped limbs, logged when run() starts
  json mapping_json_;                  // "mapping", "naming", "table", "joints_mapped", "unused_joints"
  double scale_ = 1.0;
  double frame_time_ = 0;
  std::uint64_t skeleton_id_ = 0;

  // Shared between command()/info() (any thread) and run(): lock-free for run().
  std::unique_ptr<core::PlaybackClock> clock_;
};

}  // namespace

core::TrackerType tracker_type() {
  return {"bvh", "BVH file",
          "Plays a BVH motion capture file (any hierarchy and channel order; joint names of any common convention "
          "are recognised: CMU, Mixamo, HumanIK, Biovision, 3ds Max Biped, Blender, Unity, Unreal, Xsens, Perception "
          "Neuron, Rokoko, OptiTrack, Vicon, SMPL, Daz, Azure Kinect; or a custom mapping) as one live skeleton",
          param_specs(),
          [](const core::Params& p, const core::FactoryEnv& env) -> std::unique_ptr<core::Tracker> {
            return std::make_unique<BvhTracker>(p, env);
          }};
}

}  // namespace mh::trackers::bvh

void mh_register_tracker_bvh(mh::core::Registry& r) {
  auto type = mh::trackers::bvh::tracker_type();
  // A file from any capture system, cleaned up or keyframed: nothing says which joints are
  // better, so the neutral weight.
  type.accuracy = mh::core::AccuracyProfile::neutral();
  r.trackers.add(std::move(type));
}
