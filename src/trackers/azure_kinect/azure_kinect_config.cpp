#include "trackers/azure_kinect/azure_kinect_config.hpp"

#include <algorithm>
#include <array>

namespace mh::trackers::azure_kinect {

namespace {

using core::ParamSpec;
using core::ParamType;

template <typename E, std::size_t N>
E pick(const std::array<const char*, N>& names, const std::string& v) {
  for (std::size_t i = 0; i < N; ++i)
    if (v == names[i]) return static_cast<E>(i);
  return static_cast<E>(0);  // unreachable after validation against the same choices
}

constexpr std::array<const char*, 4> kDepthModes = {"nfov_binned", "nfov_unbinned", "wfov_binned", "wfov_unbinned"};
constexpr std::array<const char*, 5> kProcessing = {"gpu", "cpu", "cuda", "directml", "tensorrt"};
constexpr std::array<const char*, 4> kOrientations = {"default", "clockwise90", "counterclockwise90", "flip180"};
constexpr std::array<const char*, 3> kSync = {"standalone", "master", "subordinate"};

template <std::size_t N>
std::vector<std::string> list(const std::array<const char*, N>& a) {
  return {a.begin(), a.end()};
}

}  // namespace

std::vector<ParamSpec> live_param_specs() {
  return {
      {.key = "serial", .type = ParamType::String, .default_value = "",
       .description = "serial number of the device to open; empty = the first device found"},
      {.key = "depth_mode", .type = ParamType::String, .default_value = "nfov_unbinned",
       .description = "depth camera mode (narrow/wide field of view, 2x2 binned or not); wfov_unbinned allows 15 "
                      "fps at most",
       .choices = list(kDepthModes)},
      {.key = "fps", .type = ParamType::Int, .default_value = 30, .description = "camera frame rate", .unit = "Hz",
       .min = 5.0, .max = 30.0},
      {.key = "processing_mode", .type = ParamType::String, .default_value = "gpu",
       .description = "body tracking back end: gpu = the SDK's default, cpu, cuda, directml (Windows), tensorrt",
       .choices = list(kProcessing)},
      {.key = "gpu_device_id", .type = ParamType::Int, .default_value = 0,
       .description = "GPU index for the GPU back ends", .min = 0.0, .max = 64.0},
      {.key = "temporal_smoothing", .type = ParamType::Double, .default_value = 0.0,
       .description = "k4abt temporal smoothing, 0 = none .. 1 = full", .min = 0.0, .max = 1.0},
      {.key = "sensor_orientation", .type = ParamType::String, .default_value = "default",
       .description = "how the device is mounted", .choices = list(kOrientations)},
      {.key = "model_path", .type = ParamType::Path, .default_value = "",
       .description = "body tracking model file; empty = the SDK's default (full) model"},
      {.key = "sync", .type = ParamType::String, .default_value = "standalone",
       .description = "wired sync role when several devices share a sync cable", .choices = list(kSync)},
      {.key = "subordinate_delay_usec", .type = ParamType::Int, .default_value = 0,
       .description = "subordinate capture delay after the master, to keep the depth lasers of several devices apart",
       .unit = "us", .min = 0.0, .max = 100000.0},
      {.key = "timeout_ms", .type = ParamType::Int, .default_value = 1000,
       .description = "wait for a capture or body frame before reporting an error", .unit = "ms", .min = 50.0,
       .max = 60000.0},
  };
}

LiveConfig parse_live_config(const core::Params& p) {
  LiveConfig c;
  c.serial = p.get<std::string>("serial");
  c.depth_mode = pick<DepthMode>(kDepthModes, p.get<std::string>("depth_mode"));
  c.fps = p.get<int>("fps");
  if (c.fps != 5 && c.fps != 15 && c.fps != 30)
    throw core::ConfigError("fps", "fps must be 5, 15 or 30 (got " + std::to_string(c.fps) + ")");
  if (c.depth_mode == DepthMode::WfovUnbinned && c.fps > 15)
    throw core::ConfigError("fps", "depth_mode wfov_unbinned runs at 15 fps at most (got " + std::to_string(c.fps) +
                                       "); use 5 or 15, or wfov_binned");
  c.processing = pick<ProcessingMode>(kProcessing, p.get<std::string>("processing_mode"));
  c.gpu_device_id = p.get<int>("gpu_device_id");
  c.temporal_smoothing = static_cast<float>(p.get<double>("temporal_smoothing"));
  c.orientation = pick<SensorOrientation>(kOrientations, p.get<std::string>("sensor_orientation"));
  c.model_path = p.get<std::string>("model_path");
  c.sync = pick<SyncMode>(kSync, p.get<std::string>("sync"));
  c.subordinate_delay_usec = p.get<int>("subordinate_delay_usec");
  if (c.subordinate_delay_usec != 0 && c.sync != SyncMode::Subordinate)
    throw core::ConfigError("subordinate_delay_usec", "subordinate_delay_usec needs sync = \"subordinate\"");
  c.timeout_ms = p.get<int>("timeout_ms");
  return c;
}

std::optional<std::size_t> select_device(const std::vector<std::string>& serials, const std::string& wanted,
                                         std::string& error) {
  if (serials.empty()) {
    error = "no Azure Kinect device found";
    return std::nullopt;
  }
  if (wanted.empty()) return 0;
  const auto it = std::find(serials.begin(), serials.end(), wanted);
  if (it != serials.end()) return static_cast<std::size_t>(it - serials.begin());
  std::string found;
  for (const auto& s : serials) found += (found.empty() ? "" : ", ") + (s.empty() ? std::string("(unreadable)") : s);
  error = "no Azure Kinect device with serial '" + wanted + "' (found: " + found + ")";
  return std::nullopt;
}

}  // namespace mh::trackers::azure_kinect
