#include "app/config.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <toml++/toml.h>

namespace mh::app {

namespace fs = std::filesystem;
using nlohmann::json;

ConfigFileError::ConfigFileError(std::string file, int line, std::string key, std::string message)
    : std::runtime_error(file + ":" + std::to_string(line) + ": " + (key.empty() ? "" : key + ": ") + message),
      file_(std::move(file)),
      line_(line),
      key_(std::move(key)),
      message_(std::move(message)) {}

namespace {

int line_of(const toml::node* n) { return n ? static_cast<int>(n->source().begin.line) : 0; }

// Converts a TOML value to JSON (the form parameters travel in).
json to_json(const toml::node& n) {
  if (auto* t = n.as_table()) {
    json o = json::object();
    for (auto&& [k, v] : *t) o[std::string(k.str())] = to_json(v);
    return o;
  }
  if (auto* a = n.as_array()) {
    json arr = json::array();
    for (auto&& v : *a) arr.push_back(to_json(v));
    return arr;
  }
  if (auto v = n.value_exact<std::int64_t>()) return *v;
  if (auto v = n.value_exact<double>()) return *v;
  if (auto v = n.value_exact<bool>()) return *v;
  if (auto v = n.value_exact<std::string>()) return *v;
  // Dates and times: keep their TOML text.
  std::ostringstream s;
  if (auto* d = n.as_date()) s << *d;
  else if (auto* t = n.as_time()) s << *t;
  else if (auto* dt = n.as_date_time()) s << *dt;
  return s.str();
}

class Parser {
 public:
  Parser(std::string file, const core::Registry& registry) : file_(std::move(file)), registry_(registry) {}

  [[noreturn]] void fail(const toml::node* n, const std::string& key, const std::string& msg) const {
    throw ConfigFileError(file_, line_of(n), key, msg);
  }

  // Line of `key` (dotted, e.g. "transform.scale") inside `tbl`, else of the table.
  int line_in(const toml::table& tbl, const std::string& key) const {
    const toml::node* n = tbl.at_path(key).node();
    if (!n) {
      auto dot = key.find('.');
      if (dot != std::string::npos) n = tbl.at_path(key.substr(0, dot)).node();
    }
    return line_of(n ? n : &tbl);
  }

  double number(const toml::node& n, const std::string& key, double lo, double hi) const {
    auto v = n.value<double>();
    if (!v || !n.is_number()) fail(&n, key, "expected a number, got " + std::string(toml_type(n)));
    if (!std::isfinite(*v) || *v < lo || *v > hi)
      fail(&n, key, "expected a value in [" + fmt(lo) + ", " + fmt(hi) + "], got " + fmt(*v));
    return *v;
  }

  Eigen::Vector3d vec3(const toml::node& n, const std::string& key) const {
    auto* a = n.as_array();
    if (!a || a->size() != 3) fail(&n, key, "expected an array of 3 numbers");
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) v[i] = number(*a->get(i), key, -1e6, 1e6);
    return v;
  }

  static std::string_view toml_type(const toml::node& n) {
    switch (n.type()) {
      case toml::node_type::table: return "table";
      case toml::node_type::array: return "array";
      case toml::node_type::string: return "string";
      case toml::node_type::integer: return "integer";
      case toml::node_type::floating_point: return "float";
      case toml::node_type::boolean: return "boolean";
      default: return "date/time";
    }
  }
  static std::string fmt(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  }

  void parse_hub(const toml::table& t, HubConfig& cfg) const {
    for (auto&& [k, v] : t) {
      const std::string key(k.str());
      if (key == "skeleton_timeout") {
        cfg.hub.skeleton_timeout_s = number(v, "hub.skeleton_timeout", 0.01, 3600);
      } else if (key == "ring_capacity") {
        cfg.hub.ring_capacity = static_cast<std::size_t>(number(v, "hub.ring_capacity", 2, 65536));
      } else if (key == "network_thread") {
        auto s = v.value<std::string>();
        if (!s || (*s != "hub" && *s != "io")) fail(&v, "hub.network_thread", "expected \"hub\" or \"io\"");
        cfg.hub.network_thread = *s == "io" ? hub::NetworkThread::Io : hub::NetworkThread::Hub;
      } else if (key == "log_level") {
        static const std::set<std::string> levels = {"trace", "debug", "info", "warn", "error", "critical", "off"};
        auto s = v.value<std::string>();
        if (!s || !levels.count(*s)) fail(&v, "hub.log_level", "expected one of trace, debug, info, warn, error, critical, off");
        cfg.log_level = *s;
      } else {
        fail(&v, "hub." + key, "unknown key (expected skeleton_timeout, ring_capacity, network_thread, log_level)");
      }
    }
  }

  core::TransformSpec transform(const toml::node& n) const {
    auto* t = n.as_table();
    if (!t) fail(&n, "transform", "expected a table with position, rotation, scale");
    core::TransformSpec spec;
    for (auto&& [k, v] : *t) {
      const std::string key(k.str());
      if (key == "position") spec.position = vec3(v, "transform.position");
      else if (key == "rotation") spec.rotation_deg = vec3(v, "transform.rotation");
      else if (key == "scale") {
        spec.scale = vec3(v, "transform.scale");
        if ((spec.scale.array() <= 0.0).any()) fail(&v, "transform.scale", "scale must be positive");
      } else {
        fail(&v, "transform." + key, "unknown key (expected position, rotation, scale)");
      }
    }
    return spec;
  }

  // The id every [[tracker]] and [[fusion]] table must carry (`why` says so when missing).
  core::TrackerId stable_id(const toml::table& t, const std::string& where, const std::string& why) const {
    const toml::node* id = t.get("id");
    if (!id) fail(&t, where + ".id", "missing (" + why + ")");
    auto idv = id->value_exact<std::int64_t>();
    if (!idv || *idv < 0 || *idv > core::kMaxTrackerId)
      fail(id, "id", "expected an integer in [0, " + std::to_string(core::kMaxTrackerId) + "]");
    return static_cast<core::TrackerId>(*idv);
  }

  // Keys trackers and fusion groups share besides the id; true if `key` was one of them.
  bool shared_key(const std::string& key, const toml::node& v, hub::TrackerConfig& cfg) const {
    if (key == "name") {
      if (!v.is_string()) fail(&v, "name", "expected a string");
      cfg.name = *v.value<std::string>();
      return true;
    }
    if (key == "enabled") {
      if (!v.is_boolean()) fail(&v, "enabled", "expected true or false");
      cfg.enabled = *v.value<bool>();
      return true;
    }
    return false;
  }

  hub::TrackerConfig tracker(const toml::table& t, std::size_t index) const {
    hub::TrackerConfig cfg;
    const std::string where = "tracker[" + std::to_string(index) + "]";
    cfg.id = stable_id(t, where, "every tracker needs a stable integer id");
    const toml::node* type = t.get("type");
    if (!type || !type->is_string()) fail(type ? type : &t, where + ".type", "expected a tracker type string (" + registry_.trackers.ids() + ")");
    cfg.type = *type->value<std::string>();
    for (auto&& [k, v] : t) {
      const std::string key(k.str());
      if (key == "id" || key == "type" || shared_key(key, v, cfg)) continue;
      if (key == "transform") {
        cfg.transform = transform(v);
      } else if (key == "simulate" || key == "filter") {
        if (!v.is_table()) fail(&v, key, "expected a table ([tracker." + key + "])");
        (key == "simulate" ? cfg.simulate : cfg.filter) = to_json(v);
      } else {
        cfg.params[key] = to_json(v);
      }
    }
    try {
      hub::validate_tracker_config(registry_, cfg);
    } catch (const core::ConfigError& e) {
      throw ConfigFileError(file_, line_in(t, e.key()), "tracker " + std::to_string(cfg.id) + ": " + e.key(), e.what());
    }
    return cfg;
  }

  hub::OutputConfig output(const toml::table& t, std::size_t index) const {
    hub::OutputConfig cfg;
    const toml::node* type = t.get("type");
    if (!type || !type->is_string())
      fail(type ? type : &t, "output[" + std::to_string(index) + "].type", "expected an output type string (" + registry_.outputs.ids() + ")");
    cfg.type = *type->value<std::string>();
    for (auto&& [k, v] : t) {
      const std::string key(k.str());
      if (key == "type") continue;
      if (key == "name") {
        if (!v.is_string()) fail(&v, "name", "expected a string");
        cfg.name = *v.value<std::string>();
      } else {
        cfg.params[key] = to_json(v);
      }
    }
    try {
      hub::validate_output_config(registry_, cfg);
    } catch (const core::ConfigError& e) {
      throw ConfigFileError(file_, line_in(t, e.key()), "output " + cfg.type + ": " + e.key(), e.what());
    }
    return cfg;
  }

  hub::TrackerConfig fusion_group(const toml::table& t, std::size_t index) const {
    hub::TrackerConfig cfg;
    cfg.type = "fusion";
    const std::string where = "fusion[" + std::to_string(index) + "]";
    cfg.id = stable_id(t, where, "every fusion group needs a stable integer id, like a tracker");
    for (auto&& [k, v] : t) {
      const std::string key(k.str());
      if (key == "id" || shared_key(key, v, cfg)) continue;
      if (key == "type") {
        if (!v.is_string()) fail(&v, "type", "expected a string");
        cfg.type = *v.value<std::string>();
      } else {
        cfg.params[key] = to_json(v);
      }
    }
    try {
      hub::validate_processor_config(registry_, cfg);
    } catch (const core::ConfigError& e) {
      throw ConfigFileError(file_, line_in(t, e.key()), "fusion " + std::to_string(cfg.id) + ": " + e.key(), e.what());
    }
    return cfg;
  }

  template <typename F>
  void each_table(const toml::node& n, const std::string& key, F&& f) const {
    auto* arr = n.as_array();
    if (!arr) fail(&n, key, "expected [[" + key + "]] tables");
    std::size_t i = 0;
    for (auto&& e : *arr) {
      auto* t = e.as_table();
      if (!t) fail(&e, key, "expected a table");
      f(*t, i++);
    }
  }

  HubConfig parse(const toml::table& root) const {
    HubConfig cfg;
    cfg.source = file_;
    std::set<core::TrackerId> ids;
    for (auto&& [k, v] : root) {
      const std::string key(k.str());
      if (key == "hub") {
        if (!v.is_table()) fail(&v, "hub", "expected a table");
        parse_hub(*v.as_table(), cfg);
      } else if (key == "tracker") {
        each_table(v, "tracker", [&](const toml::table& t, std::size_t i) {
          auto tc = tracker(t, i);
          if (!ids.insert(tc.id).second)
            fail(t.get("id"), "id", "tracker id " + std::to_string(tc.id) + " is used twice (ids must be unique and stable)");
          cfg.trackers.push_back(std::move(tc));
        });
      } else if (key == "output") {
        each_table(v, "output", [&](const toml::table& t, std::size_t i) { cfg.outputs.push_back(output(t, i)); });
      } else if (key == "fusion") {
        each_table(v, "fusion", [&](const toml::table& t, std::size_t i) {
          auto fc = fusion_group(t, i);
          if (!ids.insert(fc.id).second)
            fail(t.get("id"), "id", "id " + std::to_string(fc.id) + " is already used by a tracker or fusion group");
          cfg.fusion.push_back(std::move(fc));
        });
      } else {
        fail(&v, key, "unknown section (expected [hub], [[tracker]], [[output]], [[fusion]])");
      }
    }
    return cfg;
  }

  // Runs each tracker factory, locating its errors at the offending key. Trackers that are
  // only unavailable now (a port in use) are returned, located, instead of thrown.
  std::vector<std::string> instantiate(const toml::table& root, const HubConfig& cfg, const core::FactoryEnv& env) const {
    std::vector<std::string> unavailable;
    const auto* trackers = root.get_as<toml::array>("tracker");
    for (std::size_t i = 0; i < cfg.trackers.size(); ++i) {
      const auto& tc = cfg.trackers[i];
      try {
        auto t = registry_.trackers.find(tc.type)->create(core::Params(tc.params), env);
        if (!tc.simulate.is_null() || !tc.filter.is_null()) {
          if (!registry_.decorate_tracker)
            throw core::ConfigError(tc.simulate.is_null() ? "filter" : "simulate", "tracker stages are not available in this build");
          registry_.decorate_tracker(std::move(t), tc.simulate, tc.filter, tc.id);
        }
      } catch (const core::UnavailableError& e) {
        const auto* t = trackers ? trackers->get(i)->as_table() : nullptr;
        unavailable.push_back(ConfigFileError(file_, t ? line_in(*t, e.key()) : 0,
                                              "tracker " + std::to_string(tc.id) + ": " + e.key(), e.what())
                                  .what());
      } catch (const core::ConfigError& e) {
        const auto* t = trackers ? trackers->get(i)->as_table() : nullptr;
        throw ConfigFileError(file_, t ? line_in(*t, e.key()) : 0, "tracker " + std::to_string(tc.id) + ": " + e.key(), e.what());
      } catch (const std::exception& e) {
        const auto* t = trackers ? trackers->get(i)->as_table() : nullptr;
        throw ConfigFileError(file_, t ? line_of(t) : 0, "tracker " + std::to_string(tc.id), e.what());
      }
    }
    // Outputs too (created, never started: no socket is sent on, no take opened), so a bad
    // output host is found by `validate` and located at its line, not only by `run`.
    const auto* outputs = root.get_as<toml::array>("output");
    for (std::size_t i = 0; i < cfg.outputs.size(); ++i) {
      const auto& oc = cfg.outputs[i];
      const auto* t = outputs && outputs->get(i) ? outputs->get(i)->as_table() : nullptr;
      try {
        registry_.outputs.find(oc.type)->create(core::Params(oc.params), env);
      } catch (const core::ConfigError& e) {
        throw ConfigFileError(file_, t ? line_in(*t, e.key()) : 0, "output " + oc.type + ": " + e.key(), e.what());
      } catch (const std::exception& e) {
        throw ConfigFileError(file_, t ? line_of(t) : 0, "output " + oc.type, e.what());
      }
    }
    return unavailable;
  }

 private:
  std::string file_;
  const core::Registry& registry_;
};

}  // namespace

HubConfig parse_config(const std::string& text, const std::string& source_name, const std::string& base_dir,
                       const core::Registry& registry, bool instantiate) {
  toml::table root;
  try {
    root = toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    throw ConfigFileError(source_name, static_cast<int>(e.source().begin.line), "", std::string(e.description()));
  }
  Parser p(source_name, registry);
  HubConfig cfg = p.parse(root);
  cfg.base_dir = base_dir;
  if (instantiate) cfg.unavailable = p.instantiate(root, cfg, core::FactoryEnv{base_dir, data_dir()});
  return cfg;
}

HubConfig load_config_file(const fs::path& path, const core::Registry& registry, bool instantiate) {
  // An ifstream opens a directory without complaint and reads it as an empty file, which
  // would pass as a valid configuration with nothing in it. (A FIFO, `<(generate)`, is fine.)
  std::error_code ec;
  if (fs::is_directory(path, ec))
    throw ConfigFileError(path.string(), 0, "", "is a directory, expected a TOML configuration file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigFileError(path.string(), 0, "", "cannot open file");
  std::ostringstream s;
  s << in.rdbuf();
  const auto base = fs::absolute(path).parent_path().string();
  return parse_config(s.str(), path.string(), base, registry, instantiate);
}

std::string data_dir() {
  if (const char* d = std::getenv("MOTIONHUB_DATA_DIR"); d && *d) return d;
  return MH_DATA_DIR;
}

const std::string& demo_config_text() {
  static const std::string text = R"toml(# MotionHub's embedded demo: one recorded mocap take and two synthetic people,
# from two "systems" with different origins, merged into one coordinate space.
[hub]
skeleton_timeout = 0.5

[[output]]
type = "mmh-osc"
host = "127.0.0.1"
port = 7000
# The original MotionHub sender's slot order, which the original MotionHub Unity plug-in
# reads (the default); "xyzw" is the standard x, y, z, w order for new consumers.
quaternion_layout = "motionhub-unity-plugin"

# CMU Graphics Lab motion capture, subject 01 trial 01 (data/cmu_01_01.bvh).
[[tracker]]
id = 1
type = "bvh"
name = "CMU 01_01 (recorded)"
file = "cmu_01_01.bvh"
scale = 0.056444   # CMU units to metres
loop = true
[tracker.transform]
position = [0.0, 0.0, -1.0]
rotation = [0.0, 0.0, 0.0]
scale = [1.0, 1.0, 1.0]

# Two procedural people, reported in the synthetic system's own frame (placed 2 m to
# the side and turned 30 degrees); its transform puts them back into the shared space.
[[tracker]]
id = 2
type = "synthetic"
name = "Synthetic people"
people = 2
rate = 60.0
seed = 7
frame_position = [2.0, 0.0, 0.0]
frame_rotation = [0.0, 30.0, 0.0]
[tracker.transform]
position = [2.0, 0.0, 0.0]
rotation = [0.0, 30.0, 0.0]
scale = [1.0, 1.0, 1.0]
)toml";
  return text;
}

namespace {

std::unique_ptr<toml::node> to_toml_node(const json& j);

toml::array to_toml_array(const json& j) {
  toml::array a;
  for (const auto& e : j) {
    if (e.is_boolean()) a.push_back(e.get<bool>());
    else if (e.is_number_integer()) a.push_back(e.get<std::int64_t>());
    else if (e.is_number()) a.push_back(e.get<double>());
    else if (e.is_string()) a.push_back(e.get<std::string>());
    else if (e.is_array()) a.push_back(to_toml_array(e));
  }
  return a;
}

void put(toml::table& t, const std::string& key, const json& v) {
  if (v.is_null()) return;
  if (v.is_boolean()) t.insert_or_assign(key, v.get<bool>());
  else if (v.is_number_integer()) t.insert_or_assign(key, v.get<std::int64_t>());
  else if (v.is_number()) t.insert_or_assign(key, v.get<double>());
  else if (v.is_string()) t.insert_or_assign(key, v.get<std::string>());
  else if (v.is_array()) t.insert_or_assign(key, to_toml_array(v));
  else if (v.is_object()) {
    toml::table sub;
    for (auto it = v.begin(); it != v.end(); ++it) put(sub, it.key(), it.value());
    t.insert_or_assign(key, std::move(sub));
  }
}

toml::array vec_array(const Eigen::Vector3d& v) { return toml::array{v.x(), v.y(), v.z()}; }

// The keys trackers and fusion groups share: id, type, name, enabled and their parameters.
toml::table common_table(const hub::TrackerConfig& c) {
  toml::table t;
  t.insert("id", static_cast<std::int64_t>(c.id));
  t.insert("type", c.type);
  t.insert("name", c.name);
  t.insert("enabled", c.enabled);
  for (auto it = c.params.begin(); it != c.params.end(); ++it) put(t, it.key(), it.value());
  return t;
}

}  // namespace

std::string to_toml(const HubConfig& config) {
  toml::table root;
  toml::table hub;
  hub.insert("skeleton_timeout", config.hub.skeleton_timeout_s);
  hub.insert("ring_capacity", static_cast<std::int64_t>(config.hub.ring_capacity));
  if (config.hub.network_thread == hub::NetworkThread::Io) hub.insert("network_thread", "io");
  hub.insert("log_level", config.log_level);
  root.insert("hub", std::move(hub));
  toml::array outputs;
  for (const auto& o : config.outputs) {
    toml::table t;
    t.insert("type", o.type);
    t.insert("name", o.name);
    for (auto it = o.params.begin(); it != o.params.end(); ++it) put(t, it.key(), it.value());
    outputs.push_back(std::move(t));
  }
  if (!outputs.empty()) root.insert("output", std::move(outputs));
  toml::array trackers;
  for (const auto& c : config.trackers) {
    toml::table t = common_table(c);
    toml::table tr;
    tr.insert("position", vec_array(c.transform.position));
    tr.insert("rotation", vec_array(c.transform.rotation_deg));
    tr.insert("scale", vec_array(c.transform.scale));
    t.insert("transform", std::move(tr));
    put(t, "simulate", c.simulate);
    put(t, "filter", c.filter);
    trackers.push_back(std::move(t));
  }
  if (!trackers.empty()) root.insert("tracker", std::move(trackers));
  toml::array fusion;
  for (const auto& c : config.fusion) fusion.push_back(common_table(c));
  if (!fusion.empty()) root.insert("fusion", std::move(fusion));
  std::ostringstream s;
  s << "# Written by MotionHub.\n" << root << "\n";
  return s.str();
}

void write_file_atomically(const fs::path& path, const std::string& text, bool backup) {
  const fs::path tmp = path.string() + ".tmp" + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot write " + tmp.string() + ": " + std::strerror(errno));
  std::size_t off = 0;
  while (off < text.size()) {
    const auto n = ::write(fd, text.data() + off, text.size() - off);
    if (n <= 0) {
      const int err = errno;
      ::close(fd);
      fs::remove(tmp);
      throw std::runtime_error("cannot write " + tmp.string() + ": " + std::strerror(err));
    }
    off += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    fs::remove(tmp);
    throw std::runtime_error("cannot flush " + tmp.string());
  }
  std::error_code ec;
  if (backup && fs::exists(path)) fs::copy_file(path, path.string() + ".bak", fs::copy_options::overwrite_existing, ec);
  if (ec) {
    fs::remove(tmp);
    throw std::runtime_error("cannot back up " + path.string() + ": " + ec.message());
  }
  fs::rename(tmp, path);
}

}  // namespace mh::app
