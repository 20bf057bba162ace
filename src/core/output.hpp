// The output plug-in interface: where the hub sends what it has merged.
//
// Outputs are called on the hub thread, in frame order, after transform, id mapping and
// posture. They must not block: a network output sends non-blocking datagrams and
// counts failures; a slow consumer (disk, browser) copies into its own bounded queue
// and works on its own thread.
#pragma once

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/params.hpp"
#include "core/skeleton.hpp"
#include "core/tracker.hpp"

namespace mh::core {

// Things that happen between frames, for outputs that track state (e.g. a UI).
struct HubEvent {
  enum class Kind { SkeletonAppeared, SkeletonLost, TrackerAdded, TrackerRemoved } kind;
  TrackerId tracker_id = 0;
  std::uint16_t skeleton_id = 0;
};

class Output {
 public:
  virtual ~Output() = default;
  // Opens sockets/files. Throws ConfigError when it cannot (bad host, port in use).
  virtual void start() {}
  virtual void stop() {}
  // Hub thread. `frame` is in hub space with hub skeleton ids.
  virtual void on_frame(const Frame& frame) = 0;
  // Hub thread, before on_frame: the frame exactly as its (enabled) tracker published it,
  // in the tracker's own space with source body ids, before transform, id mapping and
  // posture. For recorders, which keep raw data so it can be re-processed later.
  virtual void on_raw_frame(const Frame&) {}
  // The hub calls batch_until_flush(true) before the first frame and flush() after the
  // frames of each pass (what one burst brought): a network output may then queue what
  // on_frame() would send and send it all in flush(), in one syscall. Without it (a test
  // or tool driving the output directly) on_frame() sends at once.
  virtual void batch_until_flush(bool) {}
  virtual void flush() {}
  virtual void on_event(const HubEvent&) {}
  // Counters for status displays; any thread (atomics only).
  virtual nlohmann::json status() const { return nlohmann::json::object(); }
};

struct OutputType {
  std::string id;
  std::string name;
  std::string description;
  std::vector<ParamSpec> params;
  std::function<std::unique_ptr<Output>(const Params&, const FactoryEnv&)> create;
};

}  // namespace mh::core
