#include "trackers/azure_kinect/azure_kinect_tracker.hpp"

#include <fmt/format.h>
#include <k4a/k4a.h>
#include <k4abt.h>

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "core/registry.hpp"
#include "trackers/azure_kinect/azure_kinect_config.hpp"
#include "trackers/azure_kinect/k4abt_convert.hpp"

namespace mh::trackers::azure_kinect {

namespace {

using nlohmann::json;

k4a_depth_mode_t to_k4a(DepthMode m) {
  switch (m) {
    case DepthMode::NfovBinned: return K4A_DEPTH_MODE_NFOV_2X2BINNED;
    case DepthMode::NfovUnbinned: return K4A_DEPTH_MODE_NFOV_UNBINNED;
    case DepthMode::WfovBinned: return K4A_DEPTH_MODE_WFOV_2X2BINNED;
    case DepthMode::WfovUnbinned: return K4A_DEPTH_MODE_WFOV_UNBINNED;
  }
  return K4A_DEPTH_MODE_NFOV_UNBINNED;
}

k4a_fps_t to_k4a_fps(int fps) {
  return fps == 5 ? K4A_FRAMES_PER_SECOND_5 : fps == 15 ? K4A_FRAMES_PER_SECOND_15 : K4A_FRAMES_PER_SECOND_30;
}

k4abt_tracker_processing_mode_t to_k4abt(ProcessingMode m) {
  switch (m) {
    case ProcessingMode::Gpu: return K4ABT_TRACKER_PROCESSING_MODE_GPU;
    case ProcessingMode::Cpu: return K4ABT_TRACKER_PROCESSING_MODE_CPU;
    case ProcessingMode::Cuda: return K4ABT_TRACKER_PROCESSING_MODE_GPU_CUDA;
    case ProcessingMode::DirectMl: return K4ABT_TRACKER_PROCESSING_MODE_GPU_DIRECTML;
    case ProcessingMode::TensorRt: return K4ABT_TRACKER_PROCESSING_MODE_GPU_TENSORRT;
  }
  return K4ABT_TRACKER_PROCESSING_MODE_GPU;
}

k4abt_sensor_orientation_t to_k4abt(SensorOrientation o) {
  switch (o) {
    case SensorOrientation::Default: return K4ABT_SENSOR_ORIENTATION_DEFAULT;
    case SensorOrientation::Clockwise90: return K4ABT_SENSOR_ORIENTATION_CLOCKWISE90;
    case SensorOrientation::CounterClockwise90: return K4ABT_SENSOR_ORIENTATION_COUNTERCLOCKWISE90;
    case SensorOrientation::Flip180: return K4ABT_SENSOR_ORIENTATION_FLIP180;
  }
  return K4ABT_SENSOR_ORIENTATION_DEFAULT;
}

k4a_wired_sync_mode_t to_k4a(SyncMode s) {
  switch (s) {
    case SyncMode::Standalone: return K4A_WIRED_SYNC_MODE_STANDALONE;
    case SyncMode::Master: return K4A_WIRED_SYNC_MODE_MASTER;
    case SyncMode::Subordinate: return K4A_WIRED_SYNC_MODE_SUBORDINATE;
  }
  return K4A_WIRED_SYNC_MODE_STANDALONE;
}

std::string read_serial(k4a_device_t dev) {
  std::size_t size = 0;
  if (k4a_device_get_serialnum(dev, nullptr, &size) != K4A_BUFFER_RESULT_TOO_SMALL || size == 0) return {};
  std::string s(size, '\0');
  if (k4a_device_get_serialnum(dev, s.data(), &size) != K4A_BUFFER_RESULT_SUCCEEDED) return {};
  s.resize(s.find('\0') == std::string::npos ? s.size() : s.find('\0'));
  return s;
}

// Serial numbers of all installed devices, in k4a index order (a device another process
// holds open reads as "").
std::vector<std::string> list_serials() {
  std::vector<std::string> serials;
  const std::uint32_t n = k4a_device_get_installed_count();
  for (std::uint32_t i = 0; i < n; ++i) {
    k4a_device_t dev = nullptr;
    if (k4a_device_open(i, &dev) != K4A_RESULT_SUCCEEDED) {
      serials.emplace_back();
      continue;
    }
    serials.push_back(read_serial(dev));
    k4a_device_close(dev);
  }
  return serials;
}

// Releases whatever run() acquired, in reverse order, on every exit path.
struct Session {
  k4a_device_t device = nullptr;
  bool cameras = false;
  k4abt_tracker_t tracker = nullptr;
  ~Session() {
    if (tracker) {
      k4abt_tracker_shutdown(tracker);
      k4abt_tracker_destroy(tracker);
    }
    if (cameras) k4a_device_stop_cameras(device);
    if (device) k4a_device_close(device);
  }
};

class AzureKinectTracker final : public core::Tracker {
 public:
  explicit AzureKinectTracker(const core::Params& params) : config_(parse_live_config(params)) {}

  void run(core::TrackerContext& ctx) override {
    Session s;
    open(s);
    while (!ctx.stop_requested()) {
      k4a_capture_t capture = nullptr;
      const k4a_wait_result_t got = k4a_device_get_capture(s.device, &capture, config_.timeout_ms);
      if (got == K4A_WAIT_RESULT_FAILED) throw std::runtime_error(where() + "reading a capture failed (device unplugged?)");
      if (got == K4A_WAIT_RESULT_TIMEOUT) {
        timeouts_.fetch_add(1, std::memory_order_relaxed);
        ctx.report_error("no capture within timeout_ms");
        continue;
      }
      // Enqueue waits while the tracker's input queue is full (the tracker is behind); the
      // capture is ours to release either way.
      const k4a_wait_result_t queued = k4abt_tracker_enqueue_capture(s.tracker, capture, config_.timeout_ms);
      k4a_capture_release(capture);
      if (queued == K4A_WAIT_RESULT_FAILED) throw std::runtime_error(where() + "k4abt_tracker_enqueue_capture failed");
      if (queued == K4A_WAIT_RESULT_TIMEOUT) {
        ctx.stats().dropped.fetch_add(1, std::memory_order_relaxed);
        ctx.report_error("body tracker queue full: capture dropped");
      }
      // Results come out in order, a few captures behind; take all that are ready.
      for (;;) {
        k4abt_frame_t body_frame = nullptr;
        const k4a_wait_result_t popped = k4abt_tracker_pop_result(s.tracker, &body_frame, 0);
        if (popped == K4A_WAIT_RESULT_TIMEOUT) break;
        if (popped == K4A_WAIT_RESULT_FAILED) throw std::runtime_error(where() + "k4abt_tracker_pop_result failed");
        publish(ctx, body_frame);
        k4abt_frame_release(body_frame);
      }
    }
  }

  json info() const override {
    return {{"serial", serial_opened_.get()},
            {"serial_requested", config_.serial},
            {"fps", config_.fps},
            {"body_frames", body_frames_.load(std::memory_order_relaxed)},
            {"bodies_max", bodies_max_.load(std::memory_order_relaxed)},
            {"last_body_id", last_body_id_.load(std::memory_order_relaxed)},
            {"capture_timeouts", timeouts_.load(std::memory_order_relaxed)}};
  }

 private:
  std::string where() const { return "azure-kinect " + (config_.serial.empty() ? "(first device)" : config_.serial) + ": "; }

  void open(Session& s) {
    std::string error;
    const std::vector<std::string> serials = list_serials();
    const auto idx = select_device(serials, config_.serial, error);
    if (!idx) throw std::runtime_error(where() + error);
    if (k4a_device_open(static_cast<std::uint32_t>(*idx), &s.device) != K4A_RESULT_SUCCEEDED)
      throw std::runtime_error(where() + "cannot open device " + std::to_string(*idx) + " (in use by another program?)");
    serial_opened_.set(read_serial(s.device));

    k4a_device_configuration_t dc = K4A_DEVICE_CONFIG_INIT_DISABLE_ALL;
    dc.depth_mode = to_k4a(config_.depth_mode);
    dc.camera_fps = to_k4a_fps(config_.fps);
    dc.color_resolution = K4A_COLOR_RESOLUTION_OFF;
    dc.wired_sync_mode = to_k4a(config_.sync);
    dc.subordinate_delay_off_master_usec = static_cast<std::uint32_t>(config_.subordinate_delay_usec);
    if (k4a_device_start_cameras(s.device, &dc) != K4A_RESULT_SUCCEEDED)
      throw std::runtime_error(where() + "cannot start the depth camera (mode/fps/sync not supported?)");
    s.cameras = true;

    k4a_calibration_t calibration;
    if (k4a_device_get_calibration(s.device, dc.depth_mode, dc.color_resolution, &calibration) != K4A_RESULT_SUCCEEDED)
      throw std::runtime_error(where() + "cannot read the depth camera calibration");

    k4abt_tracker_configuration_t tc = K4ABT_TRACKER_CONFIG_DEFAULT;
    tc.sensor_orientation = to_k4abt(config_.orientation);
    tc.processing_mode = to_k4abt(config_.processing);
    tc.gpu_device_id = config_.gpu_device_id;
    if (!config_.model_path.empty()) tc.model_path = config_.model_path.c_str();
    if (k4abt_tracker_create(&calibration, tc, &s.tracker) != K4A_RESULT_SUCCEEDED)
      throw std::runtime_error(where() + "cannot create the body tracker (processing_mode back end or model missing?)");
    k4abt_tracker_set_temporal_smoothing(s.tracker, config_.temporal_smoothing);
  }

  void publish(core::TrackerContext& ctx, k4abt_frame_t bf) {
    body_frames_.fetch_add(1, std::memory_order_relaxed);
    core::Frame* f = ctx.begin_frame();
    if (!f) return;  // hub behind: counted as dropped by the context
    f->sequence = sequence_++;
    f->source_time_ns = static_cast<std::int64_t>(k4abt_frame_get_device_timestamp_usec(bf)) * 1000;
    const std::uint32_t n = k4abt_frame_get_num_bodies(bf);
    std::uint64_t most = bodies_max_.load(std::memory_order_relaxed);
    if (n > most) bodies_max_.store(n, std::memory_order_relaxed);
    for (std::uint32_t i = 0; i < n; ++i) {
      k4abt_skeleton_t sk;
      if (k4abt_frame_get_body_skeleton(bf, i, &sk) != K4A_RESULT_SUCCEEDED) {
        ctx.report_malformed("k4abt_frame_get_body_skeleton failed");
        continue;
      }
      body_.id = k4abt_frame_get_body_id(bf, i);
      for (std::size_t j = 0; j < kK4abtJointCount; ++j) {
        const k4abt_joint_t& kj = sk.joints[j];
        K4abtJointSample& d = body_.joints[j];
        d.position_mm = {kj.position.xyz.x, kj.position.xyz.y, kj.position.xyz.z};
        d.orientation = Eigen::Quaternionf(kj.orientation.wxyz.w, kj.orientation.wxyz.x, kj.orientation.wxyz.y,
                                           kj.orientation.wxyz.z);
        d.confidence = static_cast<std::uint8_t>(kj.confidence_level);
      }
      // The same checks as every decoder: a body with a NaN, a far-off position or a
      // non-unit orientation is malformed and left out of the frame.
      int bad_joint = -1;
      if (const auto e = check_body(body_, bad_joint); e != core::ValueError::None) {
        char why[128];
        const auto res = fmt::format_to_n(why, sizeof(why) - 1, "body {}: joint {}: {}", body_.id,
                                          azure_kinect::name(static_cast<K4abtJoint>(bad_joint)), core::describe(e));
        *res.out = '\0';
        ctx.report_malformed(why);
        continue;
      }
      core::Skeleton* out = f->add_skeleton();
      if (!out) break;  // more bodies than a frame holds (k4abt tracks far fewer)
      to_hub(body_, *out);
      last_body_id_.store(body_.id, std::memory_order_relaxed);
    }
    ctx.publish();
  }

  const LiveConfig config_;
  K4abtBody body_;  // run() thread only
  std::uint64_t sequence_ = 0;
  core::SharedText serial_opened_;
  std::atomic<std::uint64_t> body_frames_{0}, bodies_max_{0}, last_body_id_{0}, timeouts_{0};
};

}  // namespace

core::TrackerType tracker_type() {
  return {"azure-kinect", "Azure Kinect (live)",
          "Live body tracking from an Azure Kinect DK through the Sensor and Body Tracking SDKs; one tracker per "
          "device, chosen by serial number",
          live_param_specs(),
          [](const core::Params& p, const core::FactoryEnv&) -> std::unique_ptr<core::Tracker> {
            return std::make_unique<AzureKinectTracker>(p);
          }};
}

}  // namespace mh::trackers::azure_kinect

void mh_register_tracker_azure_kinect(mh::core::Registry& r) {
  auto type = mh::trackers::azure_kinect::tracker_type();
  type.accuracy = mh::trackers::azure_kinect::k4abt_accuracy();  // depth camera: poor hands and feet
  r.trackers.add(std::move(type));
}
