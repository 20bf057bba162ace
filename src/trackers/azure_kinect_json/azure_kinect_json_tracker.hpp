// The "azure-kinect-json" tracker type: plays a k4abt offline_processor JSON file (see
// k4abt_json.hpp) as a live Azure Kinect source, with the file's own timing.
//
// The file is read, validated and converted to hub skeletons (k4abt_convert.hpp) in the
// factory, so a bad file is a core::ConfigError at configuration time; frames that are
// bad in themselves are skipped and added to the tracker's malformed count when it starts.
// run() is core::run_playback on the tracker's own core::PlaybackClock (source time = seconds
// from the first frame's timestamp, so the file's real, irregular timing is kept): frame k is
// published when the clock reaches timestamp_k - timestamp_0 (no drift), with
// Frame::sequence = frame_id and Frame::source_time_ns = timestamp_usec * 1000 (device time). Each body's body_id becomes
// Skeleton::source_id unchanged (ids past 999 are the hub's business). A frame without
// bodies is published empty, so the hub times people out as the live tracker would.
// Commands (any thread): the shared playback commands (core::apply_playback_command: pause,
// resume/play, seek {"time": s from the first frame} or {"frame": index}, speed, loop, range);
// info()["playback"] is core::playback_status. While paused the held frame repeats (at the
// frame rate, at least every 0.1 s).
#pragma once

#include "core/tracker.hpp"

namespace mh::trackers::azure_kinect_json {

// The descriptor registered as "azure-kinect-json" (parameters, factory).
core::TrackerType tracker_type();

}  // namespace mh::trackers::azure_kinect_json
