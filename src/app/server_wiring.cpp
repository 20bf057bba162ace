#include "app/server_wiring.hpp"

#include "app/playback_capability.hpp"

#include "fusion/calibration.hpp"
#include "record/recorder_control.hpp"
#include "record/take_format.hpp"
#include "record/take_reader.hpp"

#include <spdlog/spdlog.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <set>
#include <iostream>

#include "core/registry.hpp"

namespace mh::app {

namespace {

// /api/recording/...: the recorder outputs of the running hub (record::RecorderControl).
// GET "" -> status; POST start|stop|toggle {"name": recorder (optional)}; GET takes.
server::CapabilityHandler recording_capability() {
  return [](const server::ApiRequest& req, const std::string& sub, const nlohmann::json& body) -> server::ApiResponse {
    auto& control = record::RecorderControl::instance();
    if (req.method == "GET" && (sub.empty() || sub == "status")) return {200, control.status()};
    if (req.method == "POST" && (sub == "start" || sub == "stop" || sub == "toggle")) {
      std::string name;
      if (body.is_object() && body.contains("name")) {
        if (!body["name"].is_string()) throw server::ApiError{400, "expected a string", "name"};
        name = body["name"].get<std::string>();
      }
      const auto results = sub == "start" ? control.start(name) : sub == "stop" ? control.stop(name) : control.toggle(name);
      if (results.empty())
        throw server::ApiError{409, "no recorder output is running (add an [[output]] with type = \"recorder\", or run with --record DIR)", "name"};
      nlohmann::json arr = nlohmann::json::array();
      bool ok = true;
      for (const auto& r : results) {
        arr.push_back({{"ok", r.ok}, {"file", r.file}, {"error", r.error}});
        ok = ok && r.ok;
      }
      return {ok ? 200 : 409, {{"results", arr}, {"status", control.status()}}};
    }
    if (req.method == "GET" && sub == "takes") {
      // The folders the running recorders write to, else the default take folder.
      std::set<std::filesystem::path> folders;
      for (const auto& r : control.status())
        for (const char* key : {"file", "last_file"})
          if (r.contains("status") && r["status"].value(key, std::string()) != "")
            folders.insert(std::filesystem::path(r["status"][key].get<std::string>()).parent_path());
      if (folders.empty()) folders.insert(record::default_take_folder());
      nlohmann::json arr = nlohmann::json::array();
      std::error_code ec;
      for (const auto& dir : folders)
      for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
        if (!e.is_regular_file() || e.path().extension().string() != record::kTakeExtension) continue;
        nlohmann::json j = {{"file", e.path().string()}};
        try {
          const auto info = record::read_take_info(e.path().string());
          // The trackers with raw frames, as a take tracker replays them (the console's "play").
          nlohmann::json trackers = nlohmann::json::array();
          for (const auto& s : info.streams) {
            if (s.kind != record::FrameKind::Raw) continue;
            nlohmann::json t = {{"id", s.tracker_id}, {"frames", s.frames}};
            if (const auto* tt = info.tracker(s.tracker_id))
              t.update({{"name", tt->name}, {"type", tt->type}, {"transform", tt->transform}});
            trackers.push_back(std::move(t));
          }
          j.update({{"name", info.name}, {"duration_s", info.duration_s}, {"frames", info.frames},
                    {"recovered", info.recovered()}, {"trackers", trackers}});
        } catch (const std::exception& ex) {
          j["error"] = ex.what();
        }
        arr.push_back(std::move(j));
      }
      nlohmann::json dirs = nlohmann::json::array();
      for (const auto& d : folders) dirs.push_back(d.string());
      return {200, {{"folders", dirs}, {"takes", arr}}};
    }
    throw server::ApiError{404, "unknown recording request " + req.method + " /api/recording/" + sub, ""};
  };
}

// /api/calibration/...: one calibration at a time through fusion::CalibrationSession.
// POST start {"reference", "target", "seconds"?}; GET -> progress (and the result once
// the collection is complete); POST apply -> the result becomes the target's transform;
// POST cancel.
server::CapabilityHandler calibration_capability(hub::Hub& hub) {
  struct State {
    std::mutex mutex;
    std::shared_ptr<fusion::CalibrationSession> session;
    std::size_t output_index = 0;
    bool output_added = false;
  };
  auto st = std::make_shared<State>();
  auto remove_output = [&hub](State& s) {
    // Only our own output: indices move when other outputs are removed.
    const auto outs = hub.output_configs();
    if (s.output_added && s.output_index < outs.size() && outs[s.output_index].type == "calibration")
      hub.remove_output(s.output_index);
    s.output_added = false;
  };
  return [&hub, st, remove_output](const server::ApiRequest& req, const std::string& sub,
                                   const nlohmann::json& body) -> server::ApiResponse {
    std::lock_guard lock(st->mutex);
    auto id_of = [&](const char* key) {
      if (!body.is_object() || !body.contains(key) || !body[key].is_number_integer())
        throw server::ApiError{400, "expected an integer tracker id", key};
      const auto id = body[key].get<int>();
      if (id < 0 || id > core::kMaxTrackerId || !hub.has_tracker(static_cast<core::TrackerId>(id)))
        throw server::ApiError{404, "no tracker with id " + std::to_string(id), key};
      return static_cast<core::TrackerId>(id);
    };
    if (req.method == "POST" && sub == "start") {
      fusion::CalibrationSession::Options o;
      o.reference = id_of("reference");
      o.target = id_of("target");
      if (o.reference == o.target) throw server::ApiError{400, "reference and target must differ", "target"};
      if (body.contains("seconds")) {
        if (!body["seconds"].is_number() || body["seconds"].get<double>() < 1 || body["seconds"].get<double>() > 600)
          throw server::ApiError{400, "expected seconds in 1..600", "seconds"};
        o.seconds = body["seconds"].get<double>();
      }
      remove_output(*st);
      st->session = std::make_shared<fusion::CalibrationSession>(o);
      st->output_index = hub.add_output(hub::OutputConfig{"calibration", "calibration", {}}, st->session->make_output());
      st->output_added = true;
      st->session->start();
      return {200, {{"started", true}, {"reference", o.reference}, {"target", o.target}, {"seconds", o.seconds}}};
    }
    if (!st->session) throw server::ApiError{404, "no calibration started (POST /api/calibration/start)", ""};
    auto& session = *st->session;
    if (req.method == "GET" && sub.empty()) {
      const auto p = session.progress();
      nlohmann::json j = {{"reference", session.options().reference},
                          {"target", session.options().target},
                          {"collecting", p.collecting},
                          {"seconds", p.seconds},  // collecting for so long
                          {"duration_s", session.options().seconds},  // of this long
                          {"fraction", p.fraction},
                          {"reference_samples", p.reference_samples},
                          {"target_samples", p.target_samples}};
      auto result = session.result();
      if (!result && p.fraction >= 1.0) {
        session.stop_collecting();
        result = session.solve();
        remove_output(*st);
      }
      if (result) j["result"] = result->to_json();
      return {200, j};
    }
    if (req.method == "POST" && sub == "apply") {
      auto result = session.result();
      if (!result) result = session.solve();
      if (!result->solved) throw server::ApiError{409, "no solution yet (people must move in view of both trackers)", ""};
      const auto target = session.options().target;
      core::TransformSpec current;
      for (const auto& t : hub.tracker_configs())
        if (t.id == target) current = t.transform;
      const auto applied = session.transform_to_apply(current, 0.0);
      hub.set_transform(target, applied);
      remove_output(*st);
      // Written to the config file before the answer: an applied calibration is the work of
      // minutes and must survive a crash right after it.
      server::ApiResponse resp{200, {{"applied", true}, {"target", target}, {"transform", server::transform_to_json(applied)},
                                     {"result", result->to_json()}}};
      resp.persist_now = true;
      return resp;
    }
    if (req.method == "POST" && sub == "cancel") {
      session.stop_collecting();
      remove_output(*st);
      st->session.reset();
      return {200, {{"cancelled", true}}};
    }
    throw server::ApiError{404, "unknown calibration request " + req.method + " /api/calibration/" + sub, ""};
  };
}

}  // namespace


std::pair<std::string, std::uint16_t> parse_listen(const std::string& listen) {
  const auto colon = listen.rfind(':');
  auto bad = [&](const std::string& why) {
    return core::ConfigError("http", "--http '" + listen + "': " + why + " (expected HOST:PORT, e.g. 127.0.0.1:8080)");
  };
  if (colon == std::string::npos || colon == 0) throw bad("missing host or port");
  std::string host = listen.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  const std::string port = listen.substr(colon + 1);
  if (port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos) throw bad("port is not a number");
  const long p = std::stol(port);
  if (p > 65535) throw bad("port out of range 0..65535");
  return {host, static_cast<std::uint16_t>(p)};
}

std::string default_state_path() {
  if (const char* f = std::getenv("MOTIONHUB_STATE_FILE"); f && *f) return f;
  if (const char* x = std::getenv("XDG_STATE_HOME"); x && *x) return std::string(x) + "/motionhub/state.toml";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.local/state/motionhub/state.toml";
  return "motionhub-state.toml";
}

ControlServerWiring::ControlServerWiring(HttpOptions options)
    : options_(std::move(options)), logs_(std::make_shared<server::LogBuffer>()) {
  if (options_.listen != "off") logs_->install_in_default_logger();
}

ControlServerWiring::~ControlServerWiring() { stop(); }

void ControlServerWiring::start(hub::Hub& hub, const HubConfig& config) {
  if (options_.listen == "off") return;
  const auto [host, port] = parse_listen(options_.listen);
  server::ServerOptions so;
  so.host = host;
  so.port = port;
  so.token = options_.token;
  so.web_root = options_.web_root.empty() ? server::default_web_root() : options_.web_root;

  const bool from_file = !config.source.empty() && config.source.front() != '<';
  persist_path_ = from_file ? config.source : (options_.state_file.empty() ? default_state_path() : options_.state_file);
  // Everything but the trackers, fusion groups and outputs is kept as loaded.
  HubConfig base = config;
  const std::string path = persist_path_;
  auto persist = [base, path, from_file](const server::PersistedState& s) {
    HubConfig out = base;
    out.trackers = s.trackers;
    out.fusion = s.fusion;
    out.outputs = s.outputs;
    const std::filesystem::path p(path);
    if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path());
    write_file_atomically(p, to_toml(out), /*backup=*/from_file);
  };
  server_ = std::make_unique<server::Server>(hub, core::builtin_registry(), so, persist, logs_);
  server_->set_capability("recording", recording_capability());
  server_->set_capability("calibration", calibration_capability(hub));
  server_->set_capability("playback", playback_capability(hub));
  try {
    server_->start();
  } catch (const core::ConfigError& e) {
    server_.reset();
    if (options_.required) throw;
    spdlog::warn("control server not started: {} (use --http HOST:PORT for another address)", e.what());
    return;
  }
  std::cout << "control server: " << server_->url() << "  (changes saved to " << persist_path_ << ")" << std::endl;
  if (server_->token_required())
    std::cout << "control server: access token " << server_->token() << " (Authorization: Bearer TOKEN or ?token=TOKEN)"
              << std::endl;
}

void ControlServerWiring::stop() {
  if (server_) server_->stop();
}

std::string ControlServerWiring::url() const { return server_ ? server_->url() : std::string(); }

}  // namespace mh::app
