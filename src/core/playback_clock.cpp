#include "core/playback_clock.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "core/tracker.hpp"

namespace mh::core {

namespace {

constexpr double kMinRangeS = 1e-3;  // a range is never empty (the loop's lap length)

// Readers never lock: the atomics the sequence lock is made of must not hide a lock either.
static_assert(std::atomic<double>::is_always_lock_free && std::atomic<std::int64_t>::is_always_lock_free &&
              std::atomic<std::uint64_t>::is_always_lock_free && std::atomic<bool>::is_always_lock_free);

double clamp_speed(double v) { return v > 0 ? std::clamp(v, kMinPlaybackSpeed, kMaxPlaybackSpeed) : 1.0; }

}  // namespace

// --- PlaybackClock -----------------------------------------------------------------------

PlaybackClock::PlaybackClock(const PlaybackSettings& s, double first_s, double end_s) {
  first_ = std::max(0.0, first_s);
  end_ = std::max(end_s, first_ + kMinRangeS);
  State st{};
  st.start = s.range_start_s >= 0 ? s.range_start_s : first_;
  st.end = s.range_end_s >= 0 ? s.range_end_s : end_;
  st.start = std::clamp(st.start, 0.0, end_ - kMinRangeS);
  st.end = std::clamp(st.end, st.start + kMinRangeS, end_);
  st.anchor_time = s.position_s >= 0 ? std::clamp(s.position_s, st.start, st.end) : st.start;
  st.jump_s = st.anchor_time;
  st.speed = clamp_speed(s.speed);
  st.paused = s.start_paused;
  st.loop = s.loop;
  std::lock_guard lock(mutex_);
  write(st);
}

PlaybackClock::State PlaybackClock::read() const {
  State s{};
  while (true) {
    const std::uint64_t a = seq_.load(std::memory_order_acquire);
    if (a & 1) continue;  // a write is in flight: it is a few stores long
    s.anchor_steady = anchor_steady_.load(std::memory_order_relaxed);
    s.anchor_time = anchor_time_.load(std::memory_order_relaxed);
    s.speed = speed_.load(std::memory_order_relaxed);
    s.start = range_start_.load(std::memory_order_relaxed);
    s.end = range_end_.load(std::memory_order_relaxed);
    s.jump_s = jump_s_.load(std::memory_order_relaxed);
    s.seeks = seeks_.load(std::memory_order_relaxed);
    s.laps = laps_.load(std::memory_order_relaxed);
    s.paused = paused_.load(std::memory_order_relaxed);
    s.loop = loop_.load(std::memory_order_relaxed);
    s.started = started_.load(std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_acquire);
    if (seq_.load(std::memory_order_relaxed) == a) return s;
  }
}

void PlaybackClock::write(const State& s) {
  const std::uint64_t q = seq_.load(std::memory_order_relaxed);
  seq_.store(q + 1, std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_release);
  anchor_steady_.store(s.anchor_steady, std::memory_order_relaxed);
  anchor_time_.store(s.anchor_time, std::memory_order_relaxed);
  speed_.store(s.speed, std::memory_order_relaxed);
  range_start_.store(s.start, std::memory_order_relaxed);
  range_end_.store(s.end, std::memory_order_relaxed);
  jump_s_.store(s.jump_s, std::memory_order_relaxed);
  seeks_.store(s.seeks, std::memory_order_relaxed);
  laps_.store(s.laps, std::memory_order_relaxed);
  paused_.store(s.paused, std::memory_order_relaxed);
  loop_.store(s.loop, std::memory_order_relaxed);
  started_.store(s.started, std::memory_order_relaxed);
  seq_.store(q + 2, std::memory_order_release);
}

PlaybackClock::Now PlaybackClock::now_of(const State& s, std::int64_t now_ns) const {
  const double r = s.paused || !s.started
                       ? s.anchor_time
                       : s.anchor_time + static_cast<double>(now_ns - s.anchor_steady) * 1e-9 * s.speed;
  if (s.loop && r >= s.end) {
    const double len = s.end - s.start;
    auto laps = static_cast<std::uint64_t>(std::floor((r - s.start) / len));
    double t = s.start + (r - s.start - static_cast<double>(laps) * len);
    if (t >= s.end) {  // rounding at a lap boundary
      t = s.start;
      ++laps;
    }
    return {std::max(t, s.start), s.seeks, s.laps + laps, s.paused, false};
  }
  if (r >= s.end) return {s.end, s.seeks, s.laps, s.paused, true};
  return {std::max(r, s.start), s.seeks, s.laps, s.paused, false};
}

PlaybackClock::State PlaybackClock::reanchored(std::int64_t now_ns) const {
  State s = read();
  const Now n = now_of(s, now_ns);
  s.anchor_time = n.time_s;
  s.anchor_steady = now_ns;
  s.laps = n.laps;  // the laps so far stay counted: a wrap is not a jump
  return s;
}

void PlaybackClock::start_once(std::int64_t now_ns) {
  std::lock_guard lock(mutex_);
  State s = read();
  if (s.started) return;
  s.started = true;
  s.anchor_steady = now_ns;
  write(s);
}

PlaybackClock::Now PlaybackClock::now(std::int64_t now_ns) const { return now_of(read(), now_ns); }

PlaybackClock::Snapshot PlaybackClock::snapshot(std::int64_t now_ns) const {
  const State s = read();
  Snapshot out{};
  static_cast<Now&>(out) = now_of(s, now_ns);
  out.jump_s = s.jump_s;
  out.speed = s.speed;
  out.loop = s.loop;
  out.started = s.started;
  out.range_start_s = s.start;
  out.range_end_s = s.end;
  return out;
}

std::int64_t PlaybackClock::steady_at(double t, std::int64_t now_ns) const {
  const State s = read();
  if (s.paused || !s.started) return std::numeric_limits<std::int64_t>::max();
  double target = t;
  const double r = s.anchor_time + static_cast<double>(now_ns - s.anchor_steady) * 1e-9 * s.speed;
  if (s.loop && r >= s.end) {
    const double len = s.end - s.start;
    target += std::floor((r - s.start) / len) * len;
  }
  // Rounded up, plus 1 ns against the rounding of now(): waking then finds `t` reached.
  const double ns = std::ceil((target - s.anchor_time) / s.speed * 1e9) + 1;
  if (ns > 9e18) return std::numeric_limits<std::int64_t>::max();
  return s.anchor_steady + static_cast<std::int64_t>(ns);
}

void PlaybackClock::pause(std::int64_t now_ns) {
  std::lock_guard lock(mutex_);
  if (read().paused) return;
  State s = reanchored(now_ns);
  s.paused = true;
  write(s);
}

void PlaybackClock::resume(std::int64_t now_ns) {
  std::lock_guard lock(mutex_);
  const State cur = read();
  if (!cur.paused && cur.started) return;
  State s = reanchored(now_ns);
  s.paused = false;
  s.started = true;
  write(s);
}

void PlaybackClock::seek(double t, std::int64_t now_ns) {
  std::lock_guard lock(mutex_);
  State s = reanchored(now_ns);
  s.anchor_time = std::clamp(t, s.start, s.end);
  s.jump_s = s.anchor_time;
  ++s.seeks;
  write(s);
}

void PlaybackClock::set_speed(double speed, std::int64_t now_ns) {
  std::lock_guard lock(mutex_);
  State s = reanchored(now_ns);
  s.speed = clamp_speed(speed);
  write(s);
}

void PlaybackClock::set_loop(bool loop, std::int64_t now_ns) {
  std::lock_guard lock(mutex_);
  State s = reanchored(now_ns);
  s.loop = loop;
  write(s);
}

void PlaybackClock::set_range(double start_s, double end_s, std::int64_t now_ns) {
  std::lock_guard lock(mutex_);
  State s = reanchored(now_ns);
  s.start = std::clamp(start_s, 0.0, end_ - kMinRangeS);
  s.end = std::clamp(end_s, s.start + kMinRangeS, end_);
  if (s.anchor_time < s.start || s.anchor_time > s.end) s.anchor_time = s.start;
  s.jump_s = s.anchor_time;
  ++s.seeks;
  write(s);
}

double PlaybackClock::range_start() const { return read().start; }
double PlaybackClock::range_end() const { return read().end; }
double PlaybackClock::speed() const { return read().speed; }
bool PlaybackClock::loop() const { return read().loop; }

// --- Frames --------------------------------------------------------------------------------

std::size_t first_frame_after(const PlaybackFrames& f, double t) {
  std::size_t lo = 0, hi = f.count();
  while (lo < hi) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (f.time_s(mid) <= t)
      lo = mid + 1;
    else
      hi = mid;
  }
  return lo;
}

std::size_t frame_at(const PlaybackFrames& f, double t) {
  const std::size_t i = first_frame_after(f, t);
  return i == 0 ? 0 : i - 1;
}

// --- Commands ------------------------------------------------------------------------------

namespace {

using nlohmann::json;

std::string seconds(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// "(got 12.5)" or "(missing)": what the caller sent for `key`.
std::string got(const json& args, const char* key) {
  if (!args.is_object() || !args.contains(key)) return "(missing)";
  return "(got " + args.at(key).dump() + ")";
}

bool has(const json& args, const char* key) { return args.is_object() && args.contains(key); }

// The finite number at `key`, or nullopt.
std::optional<double> number(const json& args, const char* key) {
  if (!has(args, key) || !args.at(key).is_number()) return std::nullopt;
  const double v = args.at(key).get<double>();
  if (!std::isfinite(v)) return std::nullopt;
  return v;
}

bool fail(std::string& error, std::string text) {
  error = std::move(text);
  return false;
}

}  // namespace

bool apply_playback_command(PlaybackClock& clock, const std::string& name, const json& args,
                            const PlaybackFrames* frames, std::string& error, std::int64_t now_ns) {
  const std::string duration = seconds(clock.end_s());
  if (name == "pause") return clock.pause(now_ns), true;
  if (name == "resume" || name == "play") return clock.resume(now_ns), true;
  if (name == "seek") {
    const bool by_time = has(args, "time"), by_frame = has(args, "frame");
    if (by_time && by_frame) return fail(error, "seek: give \"time\" or \"frame\", not both");
    if (by_frame) {
      if (!frames || frames->count() == 0)
        return fail(error, "seek: \"frame\" cannot be resolved before the source's frames are loaded; seek by "
                           "\"time\" (s)");
      const std::size_t n = frames->count();
      const auto v = number(args, "frame");
      if (!v || *v != std::floor(*v) || *v < 0 || *v >= static_cast<double>(n))
        return fail(error, "seek: \"frame\" must be an integer in 0.." + std::to_string(n - 1) + " " +
                               got(args, "frame"));
      clock.seek(frames->time_s(static_cast<std::size_t>(*v)), now_ns);
      return true;
    }
    if (by_time) {
      const auto v = number(args, "time");
      if (!v || *v < 0 || *v > clock.end_s())
        return fail(error, "seek: \"time\" must be a number of seconds in 0.." + duration + " " + got(args, "time"));
      clock.seek(*v, now_ns);
      return true;
    }
    return fail(error, "seek: expected {\"time\": seconds} or {\"frame\": index}");
  }
  if (name == "speed") {
    const auto v = number(args, "value");
    if (!v || *v < kMinPlaybackSpeed || *v > kMaxPlaybackSpeed)
      return fail(error, "speed: \"value\" must be a number in 0.01..100 " + got(args, "value"));
    clock.set_speed(*v, now_ns);
    return true;
  }
  if (name == "loop") {
    if (!has(args, "value") || !args.at("value").is_boolean())
      return fail(error, "loop: \"value\" must be true or false " + got(args, "value"));
    clock.set_loop(args.at("value").get<bool>(), now_ns);
    return true;
  }
  if (name == "range") {
    const auto start = number(args, "start");
    if (!start || *start < 0 || *start >= clock.end_s())
      return fail(error, "range: \"start\" must be a number of seconds in 0.." + duration + " " + got(args, "start"));
    const auto end = number(args, "end");
    if (!end || *end <= *start || *end > clock.end_s())
      return fail(error, "range: \"end\" must be a number of seconds greater than \"start\", at most " + duration +
                             " " + got(args, "end"));
    clock.set_range(*start, *end, now_ns);
    return true;
  }
  return fail(error, "unknown command '" + name + "' (known: pause, resume, seek, speed, loop, range, play)");
}

json playback_status(const PlaybackClock& clock, std::int64_t now_ns) {
  const PlaybackClock::Snapshot s = clock.snapshot(now_ns);
  return {{"position_s", s.time_s},
          {"duration_s", clock.end_s()},
          {"range_s", json::array({s.range_start_s, s.range_end_s})},
          {"paused", s.paused},
          {"ended", s.ended},
          {"speed", s.speed},
          {"loop", s.loop}};
}

// --- The playback loop ---------------------------------------------------------------------

namespace {

constexpr std::int64_t kCommandPollNs = 20'000'000;  // commands take effect within 20 ms
constexpr std::int64_t kMinSleepNs = 200'000;        // never spin on a due time rounded down
constexpr double kMaxLagS = 0.25;  // further behind than this (a stall, a debugger): jump, do not burst
constexpr double kPausedRepeatMaxS = 0.1;  // keep-alive while paused (the hub times skeletons out at 0.5 s)
constexpr double kEdgeS = 1e-9;  // a frame this close to a range edge counts as on it

// The first frame at or after `t` (the first frame of a range starting at `t`).
std::size_t first_frame_from(const PlaybackFrames& f, double t) {
  std::size_t lo = 0, hi = f.count();
  while (lo < hi) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (f.time_s(mid) < t - kEdgeS)
      lo = mid + 1;
    else
      hi = mid;
  }
  return lo;
}

}  // namespace

void run_playback(TrackerContext& ctx, PlaybackClock& clock, PlaybackSource& src) {
  const std::size_t n = src.count();
  if (n == 0) return;
  std::int64_t now = now_ns();
  if (clock.now(now).ended) clock.seek(clock.range_start(), now);  // a run after the end plays again
  clock.start_once(now);
  const double interval = src.interval_s() > 0 ? src.interval_s() : 1.0 / 30.0;

  std::uint64_t seeks = ~std::uint64_t{0}, laps = 0;
  std::size_t cursor = 0;  // next frame to publish
  bool have_last = false;
  std::size_t last = 0;  // last published frame: the one repeated while paused
  std::int64_t last_publish_ns = 0;
  auto emit = [&](std::size_t i) {
    src.publish(ctx, i);
    last = i;
    have_last = true;
    last_publish_ns = now;
  };

  while (!ctx.stop_requested()) {
    now = now_ns();
    const PlaybackClock::Snapshot s = clock.snapshot(now);
    const std::size_t begin = first_frame_from(src, s.range_start_s);  // the range's first frame
    const std::size_t end = first_frame_from(src, s.range_end_s);      // one past its last
    const auto repeat_ns = static_cast<std::int64_t>(std::min(interval / s.speed, kPausedRepeatMaxS) * 1e9);
    if (s.seeks != seeks || s.laps > laps + 1) {
      // Started, sought, range changed, or lapped more than once: the pose at the jump's
      // target now (if this loop noticed the jump promptly, else at the current time), then
      // the frames due since, below.
      seeks = s.seeks;
      laps = s.laps;
      const bool prompt = s.jump_s <= s.time_s && (s.time_s - s.jump_s) / s.speed <= kMaxLagS;
      cursor = std::clamp(first_frame_after(src, prompt ? s.jump_s : s.time_s), begin, end);
      if (cursor > begin)
        emit(cursor - 1);
      else if (s.paused && cursor < end)
        emit(cursor++);  // paused before the range's first frame: show that frame, not nothing
    } else if (s.laps != laps) {
      // Wrapped once: finish the lap (unless that is a stall's backlog), then from the start.
      if (cursor < end && (s.time_s - s.range_start_s + s.range_end_s - src.time_s(cursor)) / s.speed <= kMaxLagS)
        while (cursor < end) emit(cursor++);
      laps = s.laps;
      cursor = begin;
    }
    const std::size_t due_end = std::min(first_frame_after(src, s.time_s), end);
    if (due_end > cursor) {
      if ((s.time_s - src.time_s(cursor)) / s.speed > kMaxLagS) cursor = due_end - 1;
      while (cursor < due_end) emit(cursor++);
    } else if (s.paused && have_last && now - last_publish_ns >= repeat_ns) {
      emit(last);
    }
    if (s.ended) return;  // not looping and at the range end: the tracker is Finished
    std::int64_t wake = now + kCommandPollNs;
    if (s.paused) {
      if (have_last) wake = std::min(wake, last_publish_ns + repeat_ns);
    } else {
      wake = std::min(wake, clock.steady_at(cursor < end ? src.time_s(cursor) : s.range_end_s, now));
    }
    if (!ctx.sleep_until(to_time_point(std::max(wake, now + kMinSleepNs)))) break;
  }
}

}  // namespace mh::core
