#include "app/playback_capability.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/skeleton.hpp"

namespace mh::app {

namespace {

using nlohmann::json;

// The trackers' own limits (bvh, azure-kinect-json and take all accept 0.01..100).
constexpr double kMinSpeed = 0.01;
constexpr double kMaxSpeed = 100.0;

[[noreturn]] void fail(int status, std::string message, std::string key = {}) {
  throw server::ApiError{status, std::move(message), std::move(key)};
}

struct Source {
  core::TrackerId id;
  json entry;  // {"id", "name", "type", "state", "playback"}
  const json& playback() const { return entry["playback"]; }
  double range_start() const { return playback()["range_s"][0].get<double>(); }
  double range_end() const { return playback()["range_s"][1].get<double>(); }
};

// The playback trackers in a hub status snapshot, in id order. A tracker counts when its
// info() carries a well-formed "playback" object; anything else is not a playback source.
std::vector<Source> playback_sources(const json& status) {
  std::vector<Source> out;
  for (const auto& t : status["trackers"]) {
    if (t.value("kind", "") != "tracker" || !t.contains("info") || !t["info"].is_object()) continue;
    const auto& info = t["info"];
    if (!info.contains("playback") || !info["playback"].is_object()) continue;
    const auto& pb = info["playback"];
    const auto& r = pb.contains("range_s") ? pb["range_s"] : json();
    if (!r.is_array() || r.size() != 2 || !r[0].is_number() || !r[1].is_number()) continue;
    json e = {{"id", t["id"]}, {"name", t["name"]}, {"type", t["type"]}, {"state", t["state"]}, {"playback", pb}};
    if (info.contains("file")) e["file"] = info["file"];
    out.push_back({t["id"].get<core::TrackerId>(), std::move(e)});
  }
  return out;
}

json entries(const std::vector<Source>& sources) {
  json arr = json::array();
  for (const auto& s : sources) arr.push_back(s.entry);
  return arr;
}

// The sources a request acts on: the one named by "tracker", else all of them.
std::vector<Source> targets(hub::Hub& hub, const json& body) {
  auto all = playback_sources(hub.status());
  if (!body.contains("tracker")) {
    if (all.empty())
      fail(409, "no playback tracker in the hub (add a bvh, azure-kinect-json or take tracker)", "tracker");
    return all;
  }
  const auto& v = body["tracker"];
  if (!v.is_number_integer()) fail(400, "expected an integer tracker id", "tracker");
  const auto id = v.get<std::int64_t>();
  if (id < 0 || id > core::kMaxTrackerId || !hub.has_tracker(static_cast<core::TrackerId>(id)))
    fail(404, "no tracker with id " + std::to_string(id), "tracker");
  for (auto& s : all)
    if (s.id == id) return {std::move(s)};
  fail(404, "tracker " + std::to_string(id) + " is not a playback tracker (or is not running)", "tracker");
}

// Sends one tracker command; a refusal becomes a 400 naming `key` (the request field the
// command came from), a tracker without an instance a 409.
void send(hub::Hub& hub, core::TrackerId id, const std::string& name, const json& args, const std::string& key) {
  std::string error;
  if (hub.tracker_command(id, name, args, error)) return;
  const bool no_instance = error.find("no running instance") != std::string::npos;
  fail(no_instance ? 409 : 400, "tracker " + std::to_string(id) + ": " + (error.empty() ? name + " failed" : error), key);
}

double number(const json& body, const char* key) {
  const auto& v = body[key];
  if (!v.is_number()) fail(400, std::string("expected a number, got ") + v.type_name(), key);
  const double x = v.get<double>();
  if (!std::isfinite(x)) fail(400, "expected a finite number", key);
  return x;
}

}  // namespace

server::CapabilityHandler playback_capability(hub::Hub& hub) {
  // One transport at a time: a seek on several trackers is not interleaved with a pause.
  auto mutex = std::make_shared<std::mutex>();
  return [&hub, mutex](const server::ApiRequest& req, const std::string& sub, const json& raw) -> server::ApiResponse {
    std::lock_guard lock(*mutex);
    if (req.method == "GET" && (sub.empty() || sub == "status"))
      return {200, {{"trackers", entries(playback_sources(hub.status()))}}};
    if (req.method != "POST" || (sub != "play" && sub != "pause" && sub != "seek" && sub != "loop" && sub != "speed"))
      fail(404, "unknown playback request " + req.method + " /api/playback/" + sub.substr(0, 40) +
                    " (GET /api/playback; POST play, pause, seek, loop, speed)");
    const json body = raw.is_null() ? json::object() : raw;
    if (!body.is_object()) fail(400, "expected a JSON object");

    if (sub == "play" || sub == "pause") {
      server::check_keys(body, {"tracker"});
      const auto ts = targets(hub, body);
      for (const auto& s : ts) {
        if (sub == "pause") {
          send(hub, s.id, "pause", json::object(), "tracker");
          continue;
        }
        // A finished or stopped source runs again with a fresh instance (from its start).
        if (s.entry["state"] != "running") hub.start_tracker(s.id);
        // Play at the end of a range that does not loop starts it again, as a transport does.
        else if (s.playback().value("ended", false)) send(hub, s.id, "seek", {{"time", s.range_start()}}, "tracker");
        send(hub, s.id, "resume", json::object(), "tracker");
      }
    } else if (sub == "seek") {
      server::check_keys(body, {"tracker", "time", "fraction"});
      const bool has_time = body.contains("time"), has_fraction = body.contains("fraction");
      if (has_time == has_fraction)
        fail(400, "expected exactly one of {\"time\": seconds} or {\"fraction\": 0..1}", has_time ? "fraction" : "time");
      const double v = number(body, has_time ? "time" : "fraction");
      if (has_fraction && (v < 0 || v > 1)) fail(400, "expected a fraction 0..1 of the playback range", "fraction");
      const auto ts = targets(hub, body);
      std::vector<double> times;
      for (const auto& s : ts) {
        const double a = s.range_start(), b = s.range_end();
        double t = v;
        if (has_fraction) {
          t = a + v * (b - a);
          // The range end is one past the last frame: 1.0 shows the last instant.
          if (b - a > 1e-6) t = std::min(t, b - 1e-6);
        } else if (t < a || t > b) {
          fail(400, "time " + std::to_string(v) + " s is outside tracker " + std::to_string(s.id) + "'s range " +
                        std::to_string(a) + ".." + std::to_string(b) + " s", "time");
        }
        times.push_back(t);
      }
      // Checked for every target first, so an out-of-range time moves none of them.
      for (std::size_t i = 0; i < ts.size(); ++i) send(hub, ts[i].id, "seek", {{"time", times[i]}}, has_time ? "time" : "fraction");
    } else if (sub == "loop") {
      server::check_keys(body, {"tracker", "loop"});
      if (!body.contains("loop") || !body["loop"].is_boolean()) fail(400, "expected {\"loop\": true|false}", "loop");
      for (const auto& s : targets(hub, body)) send(hub, s.id, "loop", {{"value", body["loop"].get<bool>()}}, "loop");
    } else {  // speed
      server::check_keys(body, {"tracker", "speed"});
      if (!body.contains("speed")) fail(400, "expected {\"speed\": factor}", "speed");
      const double x = number(body, "speed");
      if (x < kMinSpeed || x > kMaxSpeed) fail(400, "expected a speed factor 0.01..100", "speed");
      for (const auto& s : targets(hub, body)) send(hub, s.id, "speed", {{"value", x}}, "speed");
    }

    // The state after the command, as GET reports it (only the trackers acted on).
    auto after = playback_sources(hub.status());
    if (body.contains("tracker"))
      std::erase_if(after, [&](const Source& s) { return s.id != body["tracker"].get<core::TrackerId>(); });
    // The transport is run-time state: the config keeps each source's configured start.
    server::ApiResponse resp{200, {{"ok", true}, {"trackers", entries(after)}}};
    resp.persist = false;
    return resp;
  };
}

}  // namespace mh::app
