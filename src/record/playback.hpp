// Take playback: the data of one take file loaded once, and the core::PlaybackClock shared by
// every "take" tracker playing it, so that pause, seek, speed, loop and range apply to all of
// them at once.
//
// Take time is seconds from the take start (see take_reader.hpp); it is the clock's source
// time. Thread-safety: open() from any thread (a process-wide registry under a mutex); the
// session is immutable after open() except for the clock (see core/playback_clock.hpp).
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/playback_clock.hpp"
#include "record/take_reader.hpp"

namespace mh::record {

// The streams of one take file and the clock they share.
class PlaybackSession {
 public:
  // Opens (or joins) the session for `path` and frame `kind`. The first opener's clock
  // settings win; later openers share that clock. Throws TakeError.
  static std::shared_ptr<PlaybackSession> open(const std::string& path, FrameKind kind,
                                               const core::PlaybackSettings& settings);

  const TakeInfo& info() const { return info_; }
  core::PlaybackClock& clock() { return *clock_; }
  // The recorded stream of `tracker_id`, or nullptr if the take has none.
  const Stream* stream(core::TrackerId tracker_id) const;
  // For a legacy .mmh file every tracker id plays its single stream.
  bool legacy() const { return legacy_; }

  PlaybackSession(std::string key, TakeInfo info, std::vector<Stream> streams, bool legacy,
                  const core::PlaybackSettings& s);

 private:
  std::string key_;
  TakeInfo info_;
  std::vector<Stream> streams_;
  bool legacy_;
  std::unique_ptr<core::PlaybackClock> clock_;
};

}  // namespace mh::record
