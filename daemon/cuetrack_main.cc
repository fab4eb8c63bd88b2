// cuetrack: the command-line tool.
//   cuetrack track INPUT [--det FILE] [--out FILE] [--config FILE]
//   cuetrack eval --gt GT --res RES [--json] [--rules R]
//   cuetrack watch HOST:PORT|unix:PATH [--token-file FILE] [--count N]
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <thread>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "config/config.h"
#include "core/error.h"
#include "daemon/app.h"
#include "eval/eval_command.h"
#include "eval/reid_eval.h"
#include "net/watch.h"
#include "pipeline/output/mot_result_writer.h"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

// A one-line progress display on a terminal, redrawn from a side thread so
// the pipeline never waits on the terminal.
class Progress {
 public:
  Progress(const cuetrack::Pipeline& p, int length) : p_(p), length_(length) {
    thread_ = std::thread([this] {
      const auto t0 = std::chrono::steady_clock::now();
      while (!done_.load()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const int n = p_.frames_done();
        if (length_ > 0) std::fprintf(stderr, "\r  frame %d/%d  %.1f Hz ", n, length_, s > 0 ? n / s : 0.0);
        else std::fprintf(stderr, "\r  frame %d  %.1f Hz ", n, s > 0 ? n / s : 0.0);
      }
      std::fprintf(stderr, "\r%60s\r", "");
    });
  }
  ~Progress() {
    done_.store(true);
    thread_.join();
  }

 private:
  const cuetrack::Pipeline& p_;
  int length_;
  std::atomic<bool> done_{false};
  std::thread thread_;
};

int run_track(const std::string& input, const std::string& det, const std::string& out, const std::string& config,
              int threads, const std::string& summary_file, bool quiet) {
  using namespace cuetrack;
  const Config file_cfg = config.empty() ? default_product_config() : load_config(config);
  for (const auto& w : file_cfg.warnings) std::cerr << "cuetrack: warning: " << w << "\n";
  // With a `feeds:` list, the first feed's settings apply to INPUT.
  FeedConfig cfg = file_cfg.all_feeds().front();
  cfg.source.uri = input;
  if (!det.empty()) {
    cfg.detector.kind = "file";
    cfg.detector.det_file = det;
  }
  if (!out.empty()) cfg.output.mot_file = out;
  if (threads > 0) cfg.pipeline.threads = threads;
  const std::string what = resolve_detections(cfg);

  std::unique_ptr<MotResultWriter> writer;
  std::vector<FrameSink*> sinks;
  if (!cfg.output.mot_file.empty()) {
    writer = std::make_unique<MotResultWriter>(cfg.output.mot_file);
    sinks.push_back(writer.get());
  }
  auto pipeline = build_pipeline(cfg, sinks);
  if (!quiet) std::cerr << "cuetrack: tracking " << input << " (" << what << ")\n";
  RunSummary sum;
  {
    std::unique_ptr<Progress> progress;
    if (!quiet && cfg.output.progress && isatty(STDERR_FILENO)) progress = std::make_unique<Progress>(*pipeline, -1);
    sum = pipeline->run(g_stop);
  }
  print_summary(std::cout, sum);
  if (writer) std::cout << "results: " << cfg.output.mot_file << " (" << writer->rows_written() << " rows)\n";
  if (!summary_file.empty()) {
    std::ofstream f(summary_file);
    f << summary_json(sum, cfg.source.name) << "\n";
    if (!f) throw InputError(summary_file + ": cannot write summary");
  }
  return 0;
}

// The stream token for `watch`: the first line of FILE, else $CUETRACK_TOKEN,
// else none. (Not a command-line value: argv is visible to every user.)
std::string read_token(const std::string& file) {
  if (file.empty()) {
    const char* env = std::getenv("CUETRACK_TOKEN");
    return env ? env : "";
  }
  std::ifstream in(file);
  std::string token;
  if (!in || !std::getline(in, token))
    throw cuetrack::InputError(file + ": cannot read the token (expected it on the first line)");
  while (!token.empty() && (token.back() == '\r' || token.back() == ' ' || token.back() == '\t')) token.pop_back();
  if (token.empty()) throw cuetrack::InputError(file + ":1: the token is empty");
  return token;
}

}  // namespace

// `cuetrack config-keys`: Markdown table rows, one a key (docs/config.md).
int print_config_keys(std::ostream& out, bool renamed) {
  if (renamed) {
    for (const auto& [old_key, new_key] : cuetrack::config_renamed_keys())
      out << "| `" << old_key << "` | `" << new_key << "` |\n";
    return 0;
  }
  for (const auto& k : cuetrack::config_schema()) out << cuetrack::config_key_row(k) << "\n";
  return 0;
}

int main(int argc, char** argv) {
  CLI::App app{"cuetrack: real-time multi-target tracking (Tracking The Untrackable, ICCV 2017)"};
  app.require_subcommand(1);

  std::string input, det, out, config, summary;
  int threads = 0;
  bool quiet = false;
  auto* track = app.add_subcommand("track", "Track people in a video, image folder, MOTChallenge folder or V4L2 device");
  track->add_option("INPUT", input, "video file, image folder, MOTChallenge sequence folder, /dev/videoN or rtsp:// URL")->required();
  track->add_option("--det", det, "MOTChallenge det.txt (default: the sequence's det/det.txt, else the built-in detector)");
  track->add_option("--out", out, "write MOTChallenge results here");
  track->add_option("--config", config, "YAML config file (docs/config.md)");
  track->add_option("--threads", threads, "worker threads (overrides pipeline.threads)");
  track->add_option("--summary-json", summary, "also write the run summary as JSON to this file");
  track->add_flag("--quiet", quiet, "no progress or banner on stderr");

  cuetrack::EvalOptions eo;
  auto* eval = app.add_subcommand("eval", "Score tracker results against ground truth (MOTA, IDF1, HOTA, ...)");
  eval->add_option("--gt", eo.gt, "gt.txt, or a root holding SEQ/gt/gt.txt")->required();
  eval->add_option("--res", eo.res, "result file, or a folder of SEQ.txt")->required();
  eval->add_flag("--json", eo.json, "print JSON");
  eval->add_option("--rules", eo.rules, "auto|mot15|mot17|mot20 (default auto: from the gt format)");

  std::string host_port;
  long max_messages = -1;
  auto* watch = app.add_subcommand("watch", "Print the track stream of a running cuetrackd");
  std::string token_file;
  watch->add_option("ADDRESS", host_port,
                    "where cuetrackd serves tracks: HOST:PORT (e.g. 127.0.0.1:7878) or unix:PATH")->required();
  watch->add_option("--count", max_messages, "stop after this many messages");
  watch->add_option("--token-file", token_file,
                    "file whose first line is the server's token (server.token); default: $CUETRACK_TOKEN");

  cuetrack::ReidEvalOptions ro;
  std::string reid_kind = "cnn";
  bool reid_bgr = false;
  auto* reid = app.add_subcommand("reid-eval", "Re-identification figures of an appearance model: CMC rank-1/5/10/20 and mAP");
  reid->add_option("--probe", ro.probe, "folder of probe (query) crops")->required();
  reid->add_option("--gallery", ro.gallery, "folder of gallery crops")->required();
  reid->add_option("--model", ro.model, "ONNX re-ID model (default: the project's CNN)");
  reid->add_option("--id-regex", ro.id_regex, "regex whose first group is the identity (default: file-name prefix before the first _)");
  reid->add_option("--camera-regex", ro.camera_regex, "regex whose first group is the camera (same-camera matches are excluded)");
  reid->add_option("--features", reid_kind, "cnn | histogram");
  reid->add_option("--input-width", ro.features.input_width, "model input width");
  reid->add_option("--input-height", ro.features.input_height, "model input height");
  reid->add_option("--batch", ro.features.batch, "the ONNX file's fixed batch size");
  reid->add_flag("--bgr", reid_bgr, "feed BGR instead of RGB");
  reid->add_option("--scale", ro.features.scale, "pixel scale before mean/std (e.g. 0.00392157 for x/255)");
  reid->add_option("--mean", ro.features.mean, "per-channel mean, 3 values")->expected(3);
  reid->add_option("--std", ro.features.stddev, "per-channel std, 3 values")->expected(3);

  bool renamed = false;
  auto* keys = app.add_subcommand("config-keys",
                                  "Print the configuration keys with their defaults, allowed values and meaning "
                                  "(the rows of docs/config.md), from the options schema");
  keys->add_flag("--renamed", renamed, "print the old key spellings still read (with a warning) instead");

  CLI11_PARSE(app, argc, argv);
  ro.features.kind = reid_kind;
  ro.features.rgb = !reid_bgr;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  try {
    if (*track) return run_track(input, det, out, config, threads, summary, quiet);
    if (*eval) return cuetrack::run_eval(eo, std::cout, std::cerr);
    if (*watch) return cuetrack::run_watch(host_port, std::cout, std::cerr, max_messages, read_token(token_file));
    if (*reid) return cuetrack::run_reid_eval(ro, std::cout, std::cerr);
    if (*keys) return print_config_keys(std::cout, renamed);
  } catch (const cuetrack::InputError& e) {
    std::cerr << "cuetrack: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "cuetrack: fatal: " << e.what() << "\n";
    return 3;
  }
  return 0;
}
