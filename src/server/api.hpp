// The REST control API as a pure request -> response function over a Hub (no sockets):
// the HTTP server feeds it, tests and other front ends can call it directly.
#pragma once

#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/registry.hpp"
#include "hub/hub.hpp"

namespace mh::server {

class LiveFeed;

struct ApiRequest {
  std::string method;  // "GET", "POST", "PATCH", "DELETE", ...
  std::string path;    // percent-decoded, without the query, e.g. "/api/trackers/3"
  std::map<std::string, std::string> query;
  std::string body;    // raw; JSON when present (size already limited by the server)
};

struct ApiResponse {
  int status = 200;
  nlohmann::json body = nlohmann::json::object();  // null: no body (204)
  // Set by a capability whose change must reach the config file before the answer (an
  // applied calibration), instead of with the debounced write. The answer then carries
  // "persisted" (and "persist_error" on failure).
  bool persist_now = false;
  // Cleared by a capability whose requests change nothing the config holds (the playback
  // transport), so they do not rewrite the file.
  bool persist = true;
};

// What the API persists after a change: the hub's configuration as it now stands
// (the control server's own outputs and other caller-made outputs excluded).
struct PersistedState {
  std::vector<hub::TrackerConfig> trackers;
  std::vector<hub::TrackerConfig> fusion;
  std::vector<hub::OutputConfig> outputs;
};
// Writes the state somewhere durable (the app writes the config file atomically).
// Called on a server thread; may throw (reported in status and the log).
using PersistFn = std::function<void(const PersistedState&)>;

// A capability another part of MotionHub plugs in later: calibration, recording and
// playback. It gets every request under /api/<name>/ with `subpath` the rest ("" for the
// root, "start", "takes/3"...) and `body` parsed (null if empty). Any thread; it may
// throw ApiError for 4xx answers. Until one is set, those paths answer 501.
using CapabilityHandler =
    std::function<ApiResponse(const ApiRequest& request, const std::string& subpath, const nlohmann::json& body)>;
inline const std::vector<std::string>& capability_names() {
  static const std::vector<std::string> names = {"calibration", "recording", "playback"};
  return names;
}

// A 4xx/5xx answer with a message and, for validation errors, the offending key.
struct ApiError {
  int status;
  std::string message;
  std::string key;
};

// Thread-safety: handle() may be called from several threads; mutations are serialised
// by an internal mutex (the Hub serialises its own control calls anyway). Capability
// handlers must be set before the first handle().
class Api {
 public:
  // `feed` (may be null) adds per-tracker latency to status. `on_change` is called after
  // every successful mutation (the server debounces it into a PersistFn call).
  Api(hub::Hub& hub, const core::Registry& registry, const LiveFeed* feed, std::function<void()> on_change);

  void set_capability(const std::string& name, CapabilityHandler handler);
  bool has_capability(const std::string& name) const;

  ApiResponse handle(const ApiRequest& request);

  // Hub status with per-tracker latency and the server's `extra` fields under "server".
  nlohmann::json status(const nlohmann::json& extra = nlohmann::json::object()) const;
  PersistedState persisted_state() const;
  // Fields merged into status()["server"] (clients, persistence errors...).
  void set_server_info(std::function<nlohmann::json()> f) { server_info_ = std::move(f); }
  // Writes the persisted state at once; returns {"persisted": bool, "persist_error": "..."}.
  void set_persist_now(std::function<nlohmann::json()> f) { persist_now_ = std::move(f); }

 private:
  ApiResponse route(const ApiRequest& req, const std::vector<std::string>& parts, const nlohmann::json& body);
  ApiResponse trackers_collection(const std::string& method, const nlohmann::json& body);
  ApiResponse tracker_item(const std::string& method, core::TrackerId id, const nlohmann::json& body);
  ApiResponse tracker_action(core::TrackerId id, const std::string& action, const nlohmann::json& body);
  ApiResponse outputs(const std::string& method, const std::vector<std::string>& parts, const nlohmann::json& body);
  ApiResponse fusion(const std::string& method, const std::vector<std::string>& parts, const nlohmann::json& body);
  ApiResponse capability(const ApiRequest& req, const std::vector<std::string>& parts, const nlohmann::json& body);

  nlohmann::json tracker_json(const hub::TrackerConfig& cfg, const nlohmann::json& status, bool processor) const;
  // The config of tracker or processor `id`; throws ApiError 404.
  hub::TrackerConfig find_config(core::TrackerId id, bool& processor) const;
  core::TrackerId free_id() const;
  void changed() {
    if (on_change_) on_change_();
  }

  hub::Hub& hub_;
  const core::Registry& registry_;
  const LiveFeed* feed_;
  std::function<void()> on_change_;
  std::function<nlohmann::json()> server_info_;
  std::function<nlohmann::json()> persist_now_;
  std::map<std::string, CapabilityHandler> capabilities_;
  std::mutex mutation_mutex_;
};

// JSON helpers shared with capability handlers. Throw ApiError 400 naming `key`.
core::TransformSpec parse_transform(const nlohmann::json& j, const core::TransformSpec& base, const std::string& key);
nlohmann::json transform_to_json(const core::TransformSpec& t);
// 400 naming the first key of the object `body` that is not in `allowed`.
void check_keys(const nlohmann::json& body, const std::set<std::string>& allowed);
nlohmann::json types_json(const core::Registry& registry);

}  // namespace mh::server
