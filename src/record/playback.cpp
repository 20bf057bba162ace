#include "record/playback.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <mutex>

namespace mh::record {

namespace {
std::mutex g_sessions_mutex;
std::map<std::string, std::weak_ptr<PlaybackSession>> g_sessions;
}  // namespace

PlaybackSession::PlaybackSession(std::string key, TakeInfo info, std::vector<Stream> streams, bool legacy,
                                 const core::PlaybackSettings& s)
    : key_(std::move(key)), info_(std::move(info)), streams_(std::move(streams)), legacy_(legacy) {
  double first = 1e300, last = 0, interval = 1.0 / 30.0;
  for (const auto& st : streams_) {
    if (st.frames.empty()) continue;
    first = std::min(first, st.frames.front().time_s);
    if (st.frames.back().time_s >= last) {
      last = st.frames.back().time_s;
      interval = st.frame_interval_s();
    }
  }
  if (first > last) first = last = 0;
  clock_ = std::make_unique<core::PlaybackClock>(s, first, last + interval);
}

const Stream* PlaybackSession::stream(core::TrackerId tracker_id) const {
  if (legacy_) return streams_.empty() ? nullptr : &streams_.front();
  for (const auto& s : streams_)
    if (s.tracker_id == tracker_id) return &s;
  return nullptr;
}

std::shared_ptr<PlaybackSession> PlaybackSession::open(const std::string& path, FrameKind kind,
                                                       const core::PlaybackSettings& settings) {
  std::error_code ec;
  auto canonical = std::filesystem::weakly_canonical(path, ec);
  const std::string key = (ec ? path : canonical.string()) + "#" + std::string(name(kind));
  std::lock_guard lock(g_sessions_mutex);
  if (auto it = g_sessions.find(key); it != g_sessions.end())
    if (auto s = it->second.lock()) return s;
  std::shared_ptr<PlaybackSession> session;
  if (is_legacy_mmh(path)) {
    auto legacy = read_legacy_mmh(path);
    std::vector<Stream> streams;
    streams.push_back(std::move(legacy.stream));
    session = std::make_shared<PlaybackSession>(key, std::move(legacy.info), std::move(streams), true, settings);
  } else {
    auto info = read_take_info(path);
    std::vector<Stream> streams;
    for (const auto& s : info.streams)
      if (s.kind == kind) streams.push_back(read_stream(path, kind, s.tracker_id));
    session = std::make_shared<PlaybackSession>(key, std::move(info), std::move(streams), false, settings);
  }
  g_sessions[key] = session;
  return session;
}

}  // namespace mh::record
