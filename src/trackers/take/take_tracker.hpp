// The "take" tracker type: replays one recorded tracker of a take file (or an original
// MotionHub .mmh recording) as a live source, with the recorded timing.
//
// Every "take" tracker playing the same file (and frame kind) shares one playback clock
// (record::PlaybackSession), so pause, seek, speed and loop sent to any of them apply to all
// and the trackers stay in step; `motionhub run --play TAKE` makes one per recorded tracker
// with the recorded ids. Raw frames are replayed in tracker space, so the hub's transforms,
// calibration and fusion run again with the current settings.
// Frame i is published by core::run_playback when the clock reaches its recorded receive time
// (relative to the take start), with the recorded sequence and source time. While paused the
// last frame is repeated (at the recorded frame rate, at least every 0.1 s) so skeletons stay
// alive downstream. Commands (any thread): the shared playback commands
// (core::apply_playback_command: pause, resume/play, seek {"time": s} (take time) or
// {"frame": n} (this tracker's frame index), speed, loop, range); info()["playback"] is
// core::playback_status of the shared clock.
#pragma once

#include "core/tracker.hpp"

namespace mh::trackers::take {

core::TrackerType tracker_type();

}  // namespace mh::trackers::take
