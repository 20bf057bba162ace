// Playback of recorded sources (bvh, azure-kinect-json, take): the one clock that maps steady
// time to source time (pause, seek, speed, loop, range), the one parser of the playback
// commands, the one status object, and the one real-time loop that publishes a source's frames
// on that clock.
//
// Source time: seconds on the source's own timeline (bvh, azure-kinect-json: from the first
// frame; take: from the take start, the time `seek` and `range` use), within [0, end] where end
// is the last frame's time plus one frame interval. While playing,
//   t(now) = anchor_time + (now - anchor_steady) * speed,
// wrapped into [range_start, range_end) when looping; frozen while paused; before start_once()
// it stays at its start position. Steady times are core::now_ns() nanoseconds.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>

#include "core/time.hpp"

namespace mh::core {

class TrackerContext;

inline constexpr double kMinPlaybackSpeed = 0.01, kMaxPlaybackSpeed = 100.0;

struct PlaybackSettings {
  double speed = 1.0;          // kMinPlaybackSpeed..kMaxPlaybackSpeed (clamped)
  bool loop = false;
  double range_start_s = -1;   // where playback loops back to; < 0: the source's first frame
  double range_end_s = -1;     // where it ends or wraps; < 0: the end of the source
  double position_s = -1;      // where playback starts; < 0: the range start (clamped into the range)
  bool start_paused = false;
};

// Thread-safety: every member may be called from any thread. Commands (pause, seek, ...) are
// serialised by a mutex that readers never take; readers (now, snapshot, steady_at) read a
// sequence lock over atomics, so a playback loop never waits on a command (it retries only
// while a write of a few stores is in flight) and never allocates.
class PlaybackClock {
 public:
  // `first_s`: the source's first frame time; `end_s`: its last frame time plus one interval.
  PlaybackClock(const PlaybackSettings& s, double first_s, double end_s);
  PlaybackClock(const PlaybackClock&) = delete;
  PlaybackClock& operator=(const PlaybackClock&) = delete;

  // Starts the clock at its current position if it has not started yet (first caller wins:
  // trackers sharing a clock start it together).
  void start_once(std::int64_t now_ns);

  struct Now {
    double time_s;        // current source time, in [range_start, range_end]
    std::uint64_t seeks;  // changes on every jump (seek, range change): show the new time at once
    std::uint64_t laps;   // loop wraps so far (monotonic, never reset)
    bool paused;
    bool ended;           // not looping and at the range end
  };
  Now now(std::int64_t now_ns) const;

  struct Snapshot : Now {
    double jump_s;  // where the last jump (seek, range change, the start position) went
    double speed;
    bool loop;
    bool started;
    double range_start_s, range_end_s;
  };
  // Everything at once, from one consistent read.
  Snapshot snapshot(std::int64_t now_ns) const;

  // Steady time (rounded up) at which source time `t` of the current lap is reached at the
  // current speed; INT64_MAX while paused or not started.
  std::int64_t steady_at(double t, std::int64_t now_ns) const;

  void pause(std::int64_t now_ns);
  void resume(std::int64_t now_ns);  // also starts a clock that has not started
  void seek(double t, std::int64_t now_ns);  // clamped into the range
  void set_speed(double speed, std::int64_t now_ns);  // clamped to kMin..kMaxPlaybackSpeed
  void set_loop(bool loop, std::int64_t now_ns);
  // Clamped to [0, end_s] with end > start; the position is kept if inside, else moved to
  // the start. Counts as a jump (Now::seeks changes) so loops re-show the current frame.
  void set_range(double start_s, double end_s, std::int64_t now_ns);

  double first_s() const { return first_; }  // immutable
  double end_s() const { return end_; }      // immutable: the source's full length
  double range_start() const;
  double range_end() const;
  double speed() const;
  bool loop() const;

 private:
  struct State {
    std::int64_t anchor_steady;
    double anchor_time;
    double speed;
    double start, end;
    double jump_s;              // the target of the last jump
    std::uint64_t seeks, laps;  // laps counted up to the anchor
    bool paused, loop, started;
  };
  State read() const;
  void write(const State& s);  // caller holds mutex_
  Now now_of(const State& s, std::int64_t now_ns) const;
  // Moves the anchor to `now_ns` keeping the current time and lap count (no visible jump).
  State reanchored(std::int64_t now_ns) const;

  double first_, end_;
  std::mutex mutex_;  // serialises writers only
  std::atomic<std::uint64_t> seq_{0};
  std::atomic<std::int64_t> anchor_steady_{0};
  std::atomic<double> anchor_time_{0}, speed_{1}, range_start_{0}, range_end_{0}, jump_s_{0};
  std::atomic<std::uint64_t> seeks_{0}, laps_{0};
  std::atomic<bool> paused_{false}, loop_{false}, started_{false};
};

// A source's frame timeline: frame i is at time_s(i) (source time, non-decreasing).
// Thread-safety: const and immutable while a tracker plays it.
class PlaybackFrames {
 public:
  virtual ~PlaybackFrames() = default;
  virtual std::size_t count() const = 0;
  virtual double time_s(std::size_t i) const = 0;
};

// The first frame later than `t` (count() if none); binary search.
std::size_t first_frame_after(const PlaybackFrames& f, double t);
// The last frame at or before `t` (0 if `t` is before the first); needs count() > 0.
std::size_t frame_at(const PlaybackFrames& f, double t);

// Applies one playback command to `clock`:
//   pause | resume (alias play) | seek {"time": s} or {"frame": n} | speed {"value": x in
//   0.01..100} | loop {"value": bool} | range {"start": s, "end": s}.
// `frames` resolves {"frame": n} to its time (nullptr: the source has no frame timeline yet).
// Returns false with `error` naming the command, the key and what was expected. Any thread.
bool apply_playback_command(PlaybackClock& clock, const std::string& name, const nlohmann::json& args,
                            const PlaybackFrames* frames, std::string& error, std::int64_t now_ns = core::now_ns());

// The status every playback tracker reports as info()["playback"]:
// {"position_s", "duration_s", "range_s": [start, end], "paused", "ended", "speed", "loop"},
// source time in seconds; duration_s is the source's full length (clock end_s()). Any thread.
nlohmann::json playback_status(const PlaybackClock& clock, std::int64_t now_ns = core::now_ns());

// What run_playback() needs from a tracker besides its timeline.
class PlaybackSource : public PlaybackFrames {
 public:
  // Typical frame interval (s): while paused the held frame repeats at this period scaled by
  // the speed, at least every 0.1 s, so skeletons stay alive downstream.
  virtual double interval_s() const = 0;
  // Publishes frame i through ctx (begin_frame / publish). Real-time: no allocation.
  virtual void publish(TrackerContext& ctx, std::size_t i) = 0;
};

// The playback loop of a tracker's run(): publishes every frame in the clock's range when the
// clock reaches its time, in order (frame-exact: none skipped unless the thread fell more than
// 0.25 s behind, then it jumps rather than bursts); on a jump (seek, range, start) the frame at
// the jump's target at once (a seek to frame n shows n even if the loop notices it a few ms
// later), then the frames due since; across a loop wrap the remaining frames, then from the
// range start.
// Starts the clock (start_once); a run that starts at the end of a non-looping clock first
// seeks to the range start. Returns at the end of a non-looping range (the tracker is then
// Finished) or on a stop request. Applies commands within 20 ms. No allocation, no locks
// besides TrackerContext::sleep_until.
void run_playback(TrackerContext& ctx, PlaybackClock& clock, PlaybackSource& source);

}  // namespace mh::core
