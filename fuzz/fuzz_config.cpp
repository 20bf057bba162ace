// libFuzzer: the TOML configuration file, through the parse + validate step that
// `motionhub validate` and `run` use (app::parse_config: TOML syntax, sections, common keys,
// every tracker's, processor's and output's parameters against its type, unique ids), with
// the built-in registry. Not instantiating: no factory runs, so no file but the input is read
// (relative paths resolve against an empty temporary folder). A bad file must be a
// ConfigFileError; anything else escaping is a finding.
// With MH_FUZZ_CONFIG_ROUNDTRIP=1 it also checks the API's write-back: to_toml() of a
// configuration that parsed must parse again to as many trackers, fusion groups and outputs.
// Off by default because it fails today (docs/FUZZING.md, "Open findings": a fusion table
// key with an apostrophe is accepted and then written unquoted).
#include <cstdint>
#include <cstdlib>
#include <string>

#include "app/config.hpp"
#include "core/registry.hpp"
#include "fuzz_hooks.hpp"

namespace mh::core {
const Registry& builtin_registry();
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string base = mh_fuzz::sandbox_dir();
  const auto& registry = mh::core::builtin_registry();
  const std::string text(reinterpret_cast<const char*>(data), size);
  mh::app::HubConfig cfg;
  try {
    cfg = mh::app::parse_config(text, "fuzz.toml", base, registry, false);
  } catch (const mh::app::ConfigFileError& e) {
    if (e.line() < 0) __builtin_trap();  // errors are located (0: the file as a whole)
    return 0;
  }
  static const bool roundtrip = std::getenv("MH_FUZZ_CONFIG_ROUNDTRIP") != nullptr;
  const std::string written = mh::app::to_toml(cfg);
  if (!roundtrip) return 0;
  mh::app::HubConfig again;
  try {
    again = mh::app::parse_config(written, "written.toml", base, registry, false);
  } catch (const mh::app::ConfigFileError&) {
    __builtin_trap();  // the hub would persist a file it cannot read back
  }
  if (again.trackers.size() != cfg.trackers.size() || again.outputs.size() != cfg.outputs.size() ||
      again.fusion.size() != cfg.fusion.size())
    __builtin_trap();
  return 0;
}
