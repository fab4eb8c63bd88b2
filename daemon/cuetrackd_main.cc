// cuetrackd: the tracking daemon. Runs the configured source through the
// pipeline and serves its tracks to TCP clients as JSON lines
// (docs/stream.md). SIGTERM/SIGINT drain the pipeline and flush outputs.
//
//   cuetrackd --config /etc/cuetrack/cuetrackd.yaml
//   cuetrackd --check-config FILE
#include <systemd/sd-daemon.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <iostream>
#include <thread>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "config/config.h"
#include "core/error.h"
#include "daemon/app.h"
#include "daemon/stream_sink.h"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

int run(const std::string& config_path, int wait_clients, double wait_timeout_s) {
  using namespace cuetrack;
  Config cfg = load_config(config_path);
  spdlog::set_level(spdlog::level::from_str(cfg.log.level));
  const std::string what = resolve_detections(cfg);

  TrackServer server(cfg.server);
  spdlog::info("serving tracks on {}:{}", cfg.server.host, server.port());
  StreamSink stream(server);
  std::unique_ptr<MotResultWriter> writer;
  std::vector<FrameSink*> sinks{&stream};
  if (!cfg.output.mot_file.empty()) {
    writer = std::make_unique<MotResultWriter>(cfg.output.mot_file);
    sinks.push_back(writer.get());
  }
  auto pipeline = build_pipeline(cfg, sinks);
  spdlog::info("source '{}': {} ({})", cfg.source.name, cfg.source.uri, what);

  if (wait_clients > 0) {
    spdlog::info("waiting for {} client(s) before starting", wait_clients);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_timeout_s);
    while (int(server.client_count()) < wait_clients && !g_stop.load() && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }

  sd_notify(0, "READY=1");
  RunSummary sum;
  std::exception_ptr failure;
  std::atomic<bool> running{true};
  std::thread worker([&] {
    try {
      sum = pipeline->run(g_stop);
    } catch (...) {
      failure = std::current_exception();
    }
    running.store(false);
  });
  // Status and watchdog from the main thread: the pipeline stays untouched.
  auto last = std::chrono::steady_clock::now();
  int last_frames = 0;
  while (running.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    sd_notify(0, "WATCHDOG=1");
    const auto now = std::chrono::steady_clock::now();
    const double dt = std::chrono::duration<double>(now - last).count();
    if (dt >= 5.0) {
      const int n = pipeline->frames_done();
      const double hz = (n - last_frames) / dt;
      spdlog::info("{}: frame {} at {:.1f} Hz, {} client(s)", cfg.source.name, n, hz, server.client_count());
      sd_notifyf(0, "STATUS=%s: %.1f Hz, %zu clients", cfg.source.name.c_str(), hz, server.client_count());
      last = now;
      last_frames = n;
    }
  }
  worker.join();
  sd_notify(0, "STOPPING=1");
  server.flush(std::chrono::milliseconds(3000));
  if (failure) std::rethrow_exception(failure);
  std::ostringstream os;
  print_summary(os, sum);
  spdlog::info("{} ended\n{}", cfg.source.name, os.str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"cuetrackd: the cuetrack tracking daemon"};
  std::string config = "/etc/cuetrack/cuetrackd.yaml", check;
  int wait_clients = 0;
  double wait_timeout = 30;
  app.add_option("--config", config, "YAML config file (docs/config.md)");
  app.add_option("--check-config", check, "validate this config file and exit");
  app.add_option("--wait-for-clients", wait_clients, "hold the feed until this many clients are connected");
  app.add_option("--wait-timeout", wait_timeout, "seconds to wait for those clients (then start anyway)");
  CLI11_PARSE(app, argc, argv);

  // Logs go to stderr (journald keeps them under systemd); stdout stays free.
  spdlog::set_default_logger(spdlog::stderr_color_mt("cuetrackd"));
  spdlog::set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%l] %v");
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGPIPE, SIG_IGN);
  try {
    if (!check.empty()) {
      cuetrack::load_config(check);
      std::cout << check << ": ok\n";
      return 0;
    }
    return run(config, wait_clients, wait_timeout);
  } catch (const cuetrack::InputError& e) {
    spdlog::error("{}", e.what());
    return 1;
  } catch (const std::exception& e) {
    spdlog::critical("{}", e.what());
    return 3;
  }
}
