#include "daemon/daemon.h"

#include <systemd/sd-daemon.h>

#include <algorithm>
#include <sstream>
#include <thread>
#include <utility>

#include <spdlog/spdlog.h>

#include "core/error.h"
#include "daemon/app.h"
#include "daemon/fps_gauge.h"
#include "daemon/tracker_state.h"
#include "net/messages.h"
#include "net/http_server.h"
#include "net/mqtt_publisher.h"
#include "net/stream_sink.h"
#include "net/track_server.h"
#include "pipeline/output/mot_result_writer.h"
#include "pipeline/output/relay_sink.h"

namespace cuetrack {

enum class FeedState { Starting, Running, Ended, Failed, Stopped };

static const char* state_name(FeedState s) {
  switch (s) {
    case FeedState::Starting: return "starting";
    case FeedState::Running: return "running";
    case FeedState::Ended: return "ended";
    case FeedState::Failed: return "failed";
    case FeedState::Stopped: return "stopped";
  }
  return "?";
}

struct Daemon::Feed {
  FeedConfig declared;  // as the config file gives it: what a reload compares
  FeedConfig cfg;       // as run (detections resolved)
  std::string kind;
  std::atomic<bool> stop{false};
  std::atomic<FeedState> state{FeedState::Starting};
  RelaySink relay;  // to the daemon-wide sinks, retargeted by reloads
  std::thread thread;

  mutable std::mutex mu;  // guards the members below
  std::unique_ptr<Pipeline> pipeline;
  std::string error;
  FpsGauge fps;  // started when the pipeline is built, sampled by the main loop
  std::string published_state;  // last source_state sent to stream clients (main thread only)
};

Daemon::Daemon(Options opt) : opt_(std::move(opt)), cfg_(load_config(opt_.config_path)) {
  spdlog::set_level(spdlog::level::from_str(cfg_.log.level));
  for (const auto& w : cfg_.warnings) spdlog::warn("{}", w);
  server_ = std::make_unique<TrackServer>(cfg_.server);
  stream_ = std::make_unique<StreamSink>(*server_);
  spdlog::info("serving tracks on {}:{}", cfg_.server.host, server_->port());
  start_mqtt();
  start_http();
  resolve_state();
  started_ = opt_.clock->now();
}

void Daemon::resolve_state() {
  std::string why;
  const std::string dir = resolve_state_dir(opt_.state_dir, cfg_.state, &why);
  if (dir.empty()) spdlog::info("tracker snapshots: off ({})", why);
  else if (dir != state_dir_)
    spdlog::info("tracker snapshots of live feeds: every {} s under {} ({}); restored when at most {} s old",
                 cfg_.state.interval_s, dir, why, cfg_.state.max_age_s);
  state_dir_ = dir;
}

void Daemon::start_http() {
  http_.reset();
  if (!cfg_.http.enabled) return;
  http_ = std::make_unique<HttpServer>(cfg_.http, [this] { return status(); }, *opt_.clock);
  spdlog::info("http: metrics, health and viewer on http://{}:{}/", cfg_.http.host, http_->port());
}

int Daemon::http_port() const { return http_ ? http_->port() : 0; }

void Daemon::start_mqtt() {
  mqtt_.reset();
  if (!cfg_.mqtt.enabled) return;
  mqtt_ = std::make_unique<MqttPublisher>(cfg_.mqtt, *opt_.clock);
  spdlog::info("publishing to MQTT {}:{} under '{}/{}/' as {}", cfg_.mqtt.host, cfg_.mqtt.port, cfg_.mqtt.topic_prefix,
               mqtt_->instance(), mqtt_->client_id());
}

Daemon::~Daemon() {
  retarget(true, false);  // no feed may reach the viewer sinks once the server is gone
  http_.reset();  // its thread calls status(): stop it while the feeds still exist
  stop_feeds();
}

int Daemon::stream_port() const { return server_->port(); }

void Daemon::retarget(bool with_mqtt, bool with_http) {
  std::lock_guard lk(feeds_mu_);
  for (auto& f : feeds_) {
    std::vector<FrameSink*> sinks{stream_.get()};
    if (with_mqtt && mqtt_) sinks.push_back(&mqtt_->sink(f->cfg.source.name));
    if (with_http && http_) sinks.push_back(&http_->viewer_sink(f->cfg.source.name));
    f->relay.set(std::move(sinks));
  }
}

std::unique_ptr<Daemon::Feed> Daemon::launch(const FeedConfig& declared) {
  auto feed = std::make_unique<Feed>();
  FeedConfig fc = declared;
  const std::string what = resolve_detections(fc);
  feed->declared = declared;
  feed->cfg = fc;
  feed->kind = resolve_source_kind(fc.source);
  Feed* f = feed.get();
  {
    std::vector<FrameSink*> shared{stream_.get()};
    if (mqtt_) shared.push_back(&mqtt_->sink(fc.source.name));
    if (http_) shared.push_back(&http_->viewer_sink(fc.source.name));
    f->relay.set(std::move(shared));
  }
  // Opening a source can take long (a camera, a stream): do it on the
  // feed's own thread so other feeds start regardless.
  f->thread = std::thread([f, what, state_dir = state_dir_, state = cfg_.state, clock = opt_.clock] {
    try {
      std::unique_ptr<MotResultWriter> writer;
      std::vector<FrameSink*> sinks{&f->relay};
      if (!f->cfg.output.mot_file.empty()) {
        writer = std::make_unique<MotResultWriter>(f->cfg.output.mot_file);
        sinks.push_back(writer.get());
      }
      {
        auto p = build_pipeline(f->cfg, sinks, [&](PipelineStages& st) {
          prepare_feed_state(st, f->cfg, state_dir, state, f->stop, *clock);
        });
        std::lock_guard lk(f->mu);
        f->pipeline = std::move(p);
        f->fps.start(clock->now());
      }
      spdlog::info("feed '{}': {} ({})", f->cfg.source.name, f->cfg.source.uri, what);
      f->state = FeedState::Running;
      RunSummary sum = f->pipeline->run(f->stop);
      f->state = f->stop.load() ? FeedState::Stopped : FeedState::Ended;
      std::ostringstream os;
      print_summary(os, sum);
      spdlog::info("feed '{}' {}\n{}", f->cfg.source.name, state_name(f->state), os.str());
    } catch (const std::exception& e) {
      {
        std::lock_guard lk(f->mu);
        f->error = e.what();
      }
      f->state = FeedState::Failed;
      spdlog::error("feed '{}' failed: {}", f->cfg.source.name, e.what());
    }
  });
  return feed;
}

void Daemon::start_feeds() {
  std::lock_guard lk(feeds_mu_);
  for (const FeedConfig& fc : cfg_.all_feeds()) feeds_.push_back(launch(fc));
}

void Daemon::stop_feeds() {
  std::lock_guard lk(feeds_mu_);
  for (auto& f : feeds_) f->stop = true;
  for (auto& f : feeds_)
    if (f->thread.joinable()) f->thread.join();
  feeds_.clear();
}

// A feed is kept through a reload when its configuration (as declared, with
// the top-level defaults applied) is unchanged and it has not failed: its
// pipeline, targets and ids go on. A failed one is retried.
bool Daemon::apply_reload() {
  Config next;
  try {
    next = load_config(opt_.config_path);
  } catch (const InputError& e) {
    spdlog::error("reload refused, keeping the running config: {}", e.what());
    return false;
  }
  spdlog::info("reloading {}", opt_.config_path);
  for (const auto& w : next.warnings) spdlog::warn("{}", w);

  // 1. The feed diff, by source name.
  ReloadSummary sum;
  const std::vector<FeedConfig> wanted = next.all_feeds();
  std::vector<std::unique_ptr<Feed>> keep, drop;
  {
    std::lock_guard lk(feeds_mu_);
    for (auto& f : feeds_) {
      const auto it = std::find_if(wanted.begin(), wanted.end(),
                                   [&](const FeedConfig& w) { return w.source.name == f->declared.source.name; });
      if (it != wanted.end() && *it == f->declared && f->state.load() != FeedState::Failed) {
        keep.push_back(std::move(f));
      } else {
        (it == wanted.end() ? sum.stopped : sum.restarted).push_back(f->declared.source.name);
        drop.push_back(std::move(f));
      }
    }
    feeds_.clear();
    feeds_ = std::move(keep);  // status() shows the kept feeds meanwhile
  }
  // 2. Changed and removed feeds drain (their end reaches every client).
  for (auto& f : drop) f->stop = true;
  for (auto& f : drop)
    if (f->thread.joinable()) f->thread.join();
  drop.clear();

  // 3. Daemon-wide sections. Kept feeds are retargeted, never restarted.
  if (next.server != cfg_.server) {
    sum.changed.push_back("server");
    try {
      auto server = std::make_unique<TrackServer>(next.server);
      auto stream = std::make_unique<StreamSink>(*server);
      std::unique_ptr<TrackServer> old_server;
      std::unique_ptr<StreamSink> old_stream;
      {
        std::lock_guard lk(feeds_mu_);  // status() reads server_ on the HTTP thread
        old_server = std::exchange(server_, std::move(server));
        old_stream = std::exchange(stream_, std::move(stream));
      }
      retarget();
      old_server->flush(std::chrono::milliseconds(1000));
      spdlog::info("serving tracks on {}:{}", next.server.host, server_->port());
    } catch (const InputError& e) {
      spdlog::error("reload: cannot rebind the stream server ({}); keeping {}:{}", e.what(), cfg_.server.host,
                    server_->port());
      next.server = cfg_.server;
    }
  }
  const bool mqtt_changed = next.mqtt != cfg_.mqtt, http_changed = next.http != cfg_.http;
  if (mqtt_changed) sum.changed.push_back("mqtt");
  if (http_changed) sum.changed.push_back("http");
  if (next.log != cfg_.log) sum.changed.push_back("log");
  const bool state_changed = next.state != cfg_.state;
  if (state_changed) sum.changed.push_back("state");
  cfg_ = std::move(next);
  if (state_changed) resolve_state();  // for the feeds started from now on
  spdlog::set_level(spdlog::level::from_str(cfg_.log.level));
  if (mqtt_changed || http_changed) {
    retarget(!mqtt_changed, !http_changed);  // nothing reaches what is replaced
    if (mqtt_changed) start_mqtt();
    if (http_changed) {
      try {
        start_http();
      } catch (const InputError& e) {
        spdlog::error("reload: cannot start the HTTP server: {}", e.what());
      }
    }
    retarget();
  }

  // 4. Changed and added feeds start, in the order of the file.
  {
    std::lock_guard lk(feeds_mu_);
    std::vector<std::unique_ptr<Feed>> ordered;
    for (const FeedConfig& w : cfg_.all_feeds()) {
      auto it = std::find_if(feeds_.begin(), feeds_.end(),
                             [&](const auto& f) { return f && f->declared.source.name == w.source.name; });
      if (it != feeds_.end()) {
        sum.kept.push_back(w.source.name);
        ordered.push_back(std::move(*it));
      } else {
        if (std::find(sum.restarted.begin(), sum.restarted.end(), w.source.name) == sum.restarted.end())
          sum.started.push_back(w.source.name);
        ordered.push_back(launch(w));
      }
    }
    feeds_ = std::move(ordered);
  }

  // 5. Say what reloaded: the log, the stream, MQTT.
  auto names = [](const std::vector<std::string>& v) {
    std::string out;
    for (const auto& n : v) out += (out.empty() ? "" : ", ") + n;
    return out.empty() ? std::string("-") : out;
  };
  spdlog::info("reloaded: kept {}; restarted {}; started {}; stopped {}; changed {}", names(sum.kept),
               names(sum.restarted), names(sum.started), names(sum.stopped), names(sum.changed));
  const std::string msg = encode_reload(sum);
  server_->publish(msg);
  if (mqtt_) mqtt_->publish_daemon("reload", msg);
  return true;
}

DaemonStatus Daemon::status() const {
  DaemonStatus st;
  std::lock_guard lk(feeds_mu_);  // also holds server_ still while a reload rebinds
  st.stream_clients = server_->client_count();
  st.stream = server_->stats();
  const auto now = opt_.clock->now();
  st.uptime_s = std::chrono::duration<double>(now - started_).count();
  for (const auto& f : feeds_) {
    FeedStatus fs;
    fs.name = f->cfg.source.name;
    fs.uri = f->cfg.source.uri;
    fs.kind = f->kind;
    fs.live = fs.kind == "v4l2" || fs.kind == "stream";
    fs.state = state_name(f->state.load());
    std::lock_guard flk(f->mu);
    if (f->pipeline) {
      const PipelineSnapshot snap = f->pipeline->snapshot();
      fs.source = f->pipeline->source_health();
      fs.frames = std::uint64_t(snap.frames);
      fs.dropped = snap.dropped;
      fs.tracks = snap.tracks;
      fs.last_frame = snap.last_frame;
      fs.last_frame_unix_ns = snap.last_capture_unix_ns;
      fs.latency = snap.latency;
      fs.fps = f->fps.rate(now, std::uint64_t(f->pipeline->frames_done()));
    }
    if (f->state.load() == FeedState::Failed) {
      fs.source.state = "failed";
      fs.source.last_error = f->error;
    }
    st.feeds.push_back(std::move(fs));
  }
  return st;
}

// Stream clients learn of a source's connection changes (reconnecting,
// streaming again, ended, failed) as `source_state` messages.
void Daemon::publish_source_states() {
  std::lock_guard lk(feeds_mu_);
  for (auto& f : feeds_) {
    SourceHealth h;
    std::string error;
    {
      std::lock_guard flk(f->mu);
      if (f->pipeline) h = f->pipeline->source_health();
      error = f->error;
    }
    const FeedState fs = f->state.load();
    if (fs == FeedState::Starting) continue;
    std::string state = h.state;
    if (fs == FeedState::Failed) state = "failed", h.last_error = error;
    else if (fs == FeedState::Ended || fs == FeedState::Stopped) state = "ended";
    if (state == f->published_state) continue;
    f->published_state = state;
    server_->publish(encode_source_state(f->cfg.source.name, state, h.reconnects, h.last_error));
  }
}

void Daemon::sample_fps() {
  std::lock_guard lk(feeds_mu_);
  const auto now = opt_.clock->now();
  for (auto& f : feeds_) {
    std::lock_guard flk(f->mu);
    if (f->pipeline) f->fps.sample(now, std::uint64_t(f->pipeline->frames_done()));
  }
}

void Daemon::log_status(double dt) {
  std::lock_guard lk(feeds_mu_);
  std::string status;
  const auto now = opt_.clock->now();
  for (auto& f : feeds_) {
    std::lock_guard flk(f->mu);
    if (!f->pipeline) continue;
    const int n = f->pipeline->frames_done();
    const double fps = f->fps.rate(now, std::uint64_t(n));
    if (f->state.load() == FeedState::Running && dt > 0)
      spdlog::info("{}: frame {} at {:.1f} Hz, {} client(s)", f->cfg.source.name, n, fps, server_->client_count());
    if (!status.empty()) status += "; ";
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s: %s %.1f Hz", f->cfg.source.name.c_str(), state_name(f->state.load()), fps);
    status += buf;
  }
  sd_notifyf(0, "STATUS=%s; %zu clients", status.c_str(), server_->client_count());
}

int Daemon::run(const std::atomic<bool>& stop, std::atomic<bool>& reload) {
  if (opt_.wait_for_clients > 0) {
    spdlog::info("waiting for {} client(s) before starting", opt_.wait_for_clients);
    const auto deadline = opt_.clock->now() + std::chrono::duration<double>(opt_.wait_timeout_s);
    while (int(server_->client_count()) < opt_.wait_for_clients && !stop.load() &&
           opt_.clock->now() < deadline)
      opt_.clock->sleep_for(std::chrono::milliseconds(10));
  }
  start_feeds();
  sd_notify(0, "READY=1");
  auto last_log = opt_.clock->now();
  int code = 0;
  while (!stop.load()) {
    opt_.clock->sleep_for(std::chrono::milliseconds(100));
    sd_notify(0, "WATCHDOG=1");
    publish_source_states();
    sample_fps();
    if (reload.exchange(false)) {
      sd_notify(0, "RELOADING=1");
      apply_reload();
      sd_notify(0, "READY=1");
    }
    const auto now = opt_.clock->now();
    const double dt = std::chrono::duration<double>(now - last_log).count();
    if (dt >= 5.0) {
      log_status(dt);
      last_log = now;
    }
    bool all_done = true, any_failed = false;
    {
      std::lock_guard lk(feeds_mu_);
      for (const auto& f : feeds_) {
        const FeedState s = f->state.load();
        all_done &= s == FeedState::Ended || s == FeedState::Failed;
        any_failed |= s == FeedState::Failed;
      }
    }
    if (all_done) {
      publish_source_states();
      code = any_failed ? 1 : 0;
      spdlog::info("every feed has ended; exiting");
      break;
    }
  }
  sd_notify(0, "STOPPING=1");
  stop_feeds();
  server_->flush(std::chrono::milliseconds(3000));
  return code;
}

}  // namespace cuetrack
