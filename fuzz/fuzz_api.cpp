// libFuzzer: the control API's request handling, no sockets: a request line, headers and a
// JSON body go through the server's pure helpers (http_util: parse_target's path decoding and
// query split, host_of/is_loopback_host on Host and Origin, constant_time_equal on the token)
// and then server::Api::handle, the real handlers, against a real hub::Hub (not started) with
// the built-in registry: trackers, fusion groups, outputs, their parameters, actions and
// transforms. A fresh Hub per input, so an input's outcome does not depend on the ones before.
//
// Input: up to 4 requests separated by a "\n---\n" line, applied in order to one Hub (so a
// tracker made by the first can be patched, started, removed by the next). Each request is
// "METHOD TARGET\n", then "Name: value\n" header lines, an empty line, then the body.
// Every answer must be a status 200..599 other than 500 (an unexpected exception in a
// handler) whose body serialises as the server sends it.
// Kept out: creating a "recorder" output (it writes take files where its params say); host
// names resolve numerically only (fuzz_hooks.hpp); HOME and the base/data dirs are a temporary folder.
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "core/registry.hpp"
#include "fuzz_hooks.hpp"
#include "hub/hub.hpp"
#include "server/api.hpp"
#include "server/http_util.hpp"

namespace mh::core {
const Registry& builtin_registry();
}

namespace {

std::string_view take_line(std::string_view& s) {
  const auto nl = s.find('\n');
  std::string_view line = s.substr(0, nl);
  s.remove_prefix(nl == std::string_view::npos ? s.size() : nl + 1);
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  return line;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace mh;
  static const std::string dir = mh_fuzz::sandbox_dir();
  static const auto log = std::make_shared<spdlog::logger>("fuzz", std::make_shared<spdlog::sinks::null_sink_mt>());
  static const bool quiet = [] {
    spdlog::set_default_logger(log);
    return true;
  }();
  (void)quiet;

  const auto& registry = core::builtin_registry();
  hub::Hub hub(registry, hub::HubOptions{}, core::FactoryEnv{dir, dir, {}, {}}, log);
  server::Api api(hub, registry, nullptr, {});
  std::string_view all(reinterpret_cast<const char*>(data), size);
  for (int n = 0; n < 4 && !all.empty(); ++n) {
    const auto sep = all.find("\n---\n");
    std::string_view in = all.substr(0, sep);
    all.remove_prefix(sep == std::string_view::npos ? all.size() : sep + 5);

    const std::string_view request_line = take_line(in);
    const auto sp = request_line.find(' ');
    if (sp == std::string_view::npos) continue;
    server::ApiRequest req;
    req.method = std::string(request_line.substr(0, sp));
    const auto target = server::parse_target(request_line.substr(sp + 1));
    if (!target) continue;  // the server answers 400 "malformed request target"
    req.path = target->path;
    req.query = target->query;
    while (!in.empty()) {
      const std::string_view h = take_line(in);
      if (h.empty()) break;
      const auto colon = h.find(':');
      if (colon == std::string_view::npos) continue;
      std::string_view value = h.substr(colon + 1);
      while (!value.empty() && value.front() == ' ') value.remove_prefix(1);
      const std::string host = server::host_of(value);
      (void)server::is_loopback_host(host);
      (void)server::constant_time_equal(value, "0123456789abcdef0123456789abcdef");
    }
    req.body = std::string(in);

    if (req.method == "POST" && req.path.rfind("/api/outputs", 0) == 0) {
      const auto j = nlohmann::json::parse(req.body, nullptr, false);
      if (j.is_object() && j.contains("type") && j["type"] == "recorder") return -1;
    }

    const auto res = api.handle(req);
    if (res.status < 200 || res.status > 599 || res.status == 500) __builtin_trap();
    if (!res.body.is_null()) (void)res.body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  }
  (void)api.status().dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  return 0;
}
