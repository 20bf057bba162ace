// libFuzzer: Azure Kinect body-tracking JSON (offline_processor output), from text to hub
// skeletons (the reader with its size limits, then the k4abt -> hub conversion).
#include <string_view>

#include "trackers/azure_kinect/k4abt_convert.hpp"
#include "trackers/azure_kinect_json/k4abt_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mh::trackers;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  azure_kinect_json::K4abtRecording rec;
  try {
    rec = azure_kinect_json::parse_k4abt_json(text, "fuzz.json");
  } catch (const azure_kinect_json::K4abtJsonError&) {
    return 0;  // rejected as a whole with a located message
  }
  std::int64_t last = INT64_MIN;
  mh::core::Skeleton s;
  for (const auto& f : rec.frames) {
    if (f.timestamp_usec < last) __builtin_trap();  // the reader promises increasing timestamps
    last = f.timestamp_usec;
    for (const auto& b : f.bodies) azure_kinect::to_hub(b, s);
  }
  return 0;
}
