// motionhub: the command-line entry point (run, validate, inspect, trackers).
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "app/calibrate_command.hpp"
#include "app/config.hpp"
#include "app/inspect_command.hpp"
#include "app/record_commands.hpp"
#include "app/run.hpp"
#include "core/registry.hpp"

namespace {

constexpr int kExitConfig = 2;

void print_params(const std::vector<mh::core::ParamSpec>& params) {
  for (const auto& p : params) {
    std::string line = "    " + p.key + " (" + std::string(mh::core::name(p.type));
    if (!p.unit.empty()) line += ", " + p.unit;
    line += ")";
    if (p.required) line += " required";
    else if (!p.default_value.is_null()) line += " = " + p.default_value.dump();
    if (p.min || p.max)
      line += " [" + (p.min ? fmt::format("{}", *p.min) : std::string()) + ".." + (p.max ? fmt::format("{}", *p.max) : std::string()) + "]";
    if (!p.choices.empty()) {
      std::string c;
      for (const auto& s : p.choices) c += (c.empty() ? "" : "|") + s;
      line += " {" + c + "}";
    }
    std::cout << line << "\n      " << p.description << "\n";
  }
}

template <typename T>
nlohmann::json types_json(const std::vector<T>& types) {
  nlohmann::json arr = nlohmann::json::array();
  for (const auto& t : types) {
    nlohmann::json params = nlohmann::json::array();
    for (const auto& p : t.params) params.push_back(p.to_json());
    arr.push_back({{"id", t.id}, {"name", t.name}, {"description", t.description}, {"params", params}});
    // A tracker type's fusion accuracy profile (null when it declares none).
    if constexpr (requires { t.accuracy; })
      arr.back()["accuracy"] = t.accuracy ? t.accuracy->to_json() : nlohmann::json(nullptr);
  }
  return arr;
}

int list_types(bool as_json) {
  const auto& reg = mh::core::builtin_registry();
  if (as_json) {
    std::cout << nlohmann::json{{"trackers", types_json(reg.trackers.all())}, {"outputs", types_json(reg.outputs.all())}, {"processors", types_json(reg.processors.all())}}.dump(2)
              << "\n";
    return 0;
  }
  std::cout << "Tracker types ([[tracker]] type = ...). Every tracker also takes id, name, enabled and\n"
               "[tracker.transform] position/rotation/scale.\n";
  for (const auto& t : reg.trackers.all()) {
    std::cout << "\n  " << t.id << ": " << t.name << "\n    " << t.description << "\n";
    std::cout << "    fusion accuracy: " << (t.accuracy ? t.accuracy->to_json().dump() : "none declared (weight 1)") << "\n";
    print_params(t.params);
  }
  std::cout << "\nProcessor types ([[fusion]] groups):\n";
  for (const auto& t : reg.processors.all()) {
    std::cout << "\n  " << t.id << ": " << t.name << "\n    " << t.description << "\n";
    print_params(t.params);
  }
  std::cout << "\nOutput types ([[output]] type = ...):\n";
  for (const auto& t : reg.outputs.all()) {
    std::cout << "\n  " << t.id << ": " << t.name << "\n    " << t.description << "\n";
    print_params(t.params);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Signals are taken synchronously by the main thread (sigtimedwait); block them before
  // any thread starts so every thread inherits the mask.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);

  auto logger = spdlog::stderr_color_mt("motionhub");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("[%H:%M:%S.%e] [%n] [%^%l%$] %v");

  CLI::App app{"MotionHub: merges body tracking from several systems into one space and streams it over OSC"};
  app.set_version_flag("--version", std::string("motionhub ") + MH_VERSION);
  app.require_subcommand(0, 1);

  mh::app::RunOptions run_opts;
  std::string run_config;
  auto* run = app.add_subcommand("run", "Run the hub (without CONFIG: the embedded demo)");
  run->add_option("config", run_config, "TOML configuration file");
  run->add_option("--duration", run_opts.duration_s, "Stop after this many seconds (0 = until SIGINT/SIGTERM)")->check(CLI::NonNegativeNumber);
  run->add_flag("--quiet,-q", run_opts.quiet, "No status line");
  run->add_option("--log-level", run_opts.log_level, "trace|debug|info|warn|error|off (overrides [hub] log_level)");
  run->add_option("--status-json", run_opts.status_json_path, "Write the final status as JSON to this file at exit");
  mh::app::add_http_options(*run, run_opts.http);
  run->add_option("--state-file", run_opts.http.state_file,
                  "Without CONFIG: where API changes are kept and reloaded from (default ~/.local/state/motionhub/state.toml)");
  bool print_config = false;
  run->add_flag("--print-config", print_config, "Print the configuration that would run (TOML) and exit");

  std::string validate_config;
  auto* validate = app.add_subcommand("validate", "Check a configuration file (syntax, keys, values, files)");
  validate->add_option("config", validate_config, "TOML configuration file")->required();

  mh::app::RunRecordOptions run_record;
  mh::app::add_run_record_options(*run, run_record);
  mh::app::RecordCommands record_commands;
  mh::app::add_record_commands(app, record_commands);

  mh::app::CalibrateOptions calibrate_opts;
  auto* calibrate = mh::app::add_calibrate_command(app, calibrate_opts);

  mh::app::InspectOptions inspect_opts;
  auto* inspect = mh::app::add_inspect_command(app, inspect_opts);

  bool types_json = false;
  auto* trackers = app.add_subcommand("trackers", "List tracker and output types and their properties");
  trackers->add_flag("--json", types_json, "As JSON");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  const auto& registry = mh::core::builtin_registry();
  try {
    if (*trackers) return list_types(types_json);
    if (auto code = mh::app::run_record_commands(record_commands, stop_signals)) return *code;
    if (*calibrate) return mh::app::run_calibrate(calibrate_opts, stop_signals);
    if (*inspect) return mh::app::run_inspect(inspect_opts, registry, std::cout);
    if (*validate) {
      auto cfg = mh::app::load_config_file(validate_config, registry, /*instantiate=*/true);
      // A port in use is not the file's fault (`run` retries such a tracker), but it would
      // not run now: validate says so and fails.
      for (const auto& u : cfg.unavailable) std::cerr << "motionhub: " << u << "\n";
      if (!cfg.unavailable.empty()) return kExitConfig;
      std::cout << validate_config << ": ok (" << cfg.trackers.size() << " trackers, " << cfg.outputs.size()
                << " outputs)\n";
      mh::app::print_tracker_mappings(cfg, registry, std::cout);
      return 0;
    }
    // `run` is the default command.
    // Without a config file the hub runs the embedded demo, or, once changes were made
    // through the control API, the state file they were saved to (a restart comes back the same).
    const std::string state_file =
        run_opts.http.state_file.empty() ? mh::app::default_state_path() : run_opts.http.state_file;
    const bool use_state = run_config.empty() && !print_config && run_record.play_take.empty() && std::filesystem::exists(state_file);
    const bool play_only = run_config.empty() && !run_record.play_take.empty();
    auto cfg = !run_config.empty() ? mh::app::load_config_file(run_config, registry, true)
               : play_only        ? mh::app::parse_config("[[output]]\ntype = \"mmh-osc\"\n", "<play>", "", registry, true)
               : use_state        ? mh::app::load_config_file(state_file, registry, true)
                                  : mh::app::parse_config(mh::app::demo_config_text(), "<embedded demo>", "", registry, true);
    if (use_state) {
      spdlog::info("no config given: running the saved state {} (delete it to get the demo back)", state_file);
      cfg.source = "<state>";
    }
    mh::app::apply_run_record_options(run_record, cfg);
    if (print_config) {
      std::cout << (run_config.empty() ? mh::app::demo_config_text() : mh::app::to_toml(cfg));
      return 0;
    }
    return mh::app::run_hub(cfg, run_opts, stop_signals);
  } catch (const mh::app::ConfigFileError& e) {
    std::cerr << "motionhub: " << e.what() << "\n";
    return kExitConfig;
  } catch (const mh::core::ConfigError& e) {
    std::cerr << "motionhub: " << (e.key().empty() ? "" : e.key() + ": ") << e.what() << "\n";
    return kExitConfig;
  } catch (const std::exception& e) {
    std::cerr << "motionhub: " << e.what() << "\n";
    return 1;
  }
}
