// cuetrackd: the tracking daemon. Runs the configured feeds through their
// pipelines and serves their tracks to TCP clients as JSON lines
// (docs/stream.md).
//
//   cuetrackd --config /etc/cuetrack/cuetrackd.yaml
//   cuetrackd --check-config FILE
//
// Signals: SIGTERM/SIGINT drain every pipeline and flush outputs, then exit;
// SIGHUP reloads the config (a broken file is refused, the old one kept).
// Live feeds snapshot their trackers under --state-dir (else state.dir, else
// $STATE_DIRECTORY) and restore them at start (docs/faults.md).
#include <atomic>
#include <csignal>
#include <iostream>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "config/config.h"
#include "core/error.h"
#include "daemon/daemon.h"

namespace {
std::atomic<bool> g_stop{false};
std::atomic<bool> g_reload{false};
void on_stop(int) { g_stop.store(true); }
void on_hup(int) { g_reload.store(true); }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"cuetrackd: the cuetrack tracking daemon"};
  cuetrack::Daemon::Options opt;
  opt.config_path = "/etc/cuetrack/cuetrackd.yaml";
  std::string check;
  app.add_option("--config", opt.config_path, "YAML config file (docs/config.md)");
  app.add_option("--check-config", check, "validate this config file and exit");
  app.add_option("--wait-for-clients", opt.wait_for_clients, "hold the feeds until this many clients are connected");
  app.add_option("--wait-timeout", opt.wait_timeout_s, "seconds to wait for those clients (then start anyway)");
  app.add_option("--state-dir", opt.state_dir,
                 "tracker snapshots of live feeds go here (default: state.dir, else $STATE_DIRECTORY; docs/faults.md)");
  CLI11_PARSE(app, argc, argv);

  // Logs go to stderr (journald keeps them under systemd); stdout stays free.
  spdlog::set_default_logger(spdlog::stderr_color_mt("cuetrackd"));
  spdlog::set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%l] %v");
  std::signal(SIGINT, on_stop);
  std::signal(SIGTERM, on_stop);
  std::signal(SIGHUP, on_hup);
  std::signal(SIGPIPE, SIG_IGN);
  try {
    if (!check.empty()) {
      const auto cfg = cuetrack::load_config(check);
      for (const auto& w : cfg.warnings) spdlog::warn("{}", w);
      std::cout << check << ": ok (" << cfg.all_feeds().size() << " feed(s))\n";
      return 0;
    }
    cuetrack::Daemon daemon(opt);
    return daemon.run(g_stop, g_reload);
  } catch (const cuetrack::InputError& e) {
    spdlog::error("{}", e.what());
    return 1;
  } catch (const std::exception& e) {
    spdlog::critical("{}", e.what());
    return 3;
  }
}
