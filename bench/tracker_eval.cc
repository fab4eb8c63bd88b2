// tracker_eval: a tuning aid for both lifecycles (baseline and MDP) and both
// similarities. Replays MOTChallenge public detections through make_tracker,
// optionally with pixels, and prints MOTA / IDF1 with the small scorer of
// tests/pipeline/association/mot_replay.h. The product's figures come from
// `cuetrack track` + `cuetrack eval` (bench/accuracy_report.py, docs/accuracy.md).
//
//   tracker_eval [--lifecycle baseline|mdp] [--images] [--min-score S] [key=value ...] SEQ_DIR...
//
// key=value: any config key path; a path that does not start with a section is
// a tracker key (`mdp.max_lost=20`, `similarity=learned`), others are written
// in full (`features.kind=cnn`). --images loads SEQ_DIR/img1/NNNNNN.jpg and
// fills the detection features with the configured extractor (colour
// histogram by default, `features.kind=cnn` for the project CNN); the MDP's
// optical flow then runs. tracker.learned.fps is taken from each sequence's
// seqinfo.ini unless given. Relative model paths resolve as in the product.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "config/config.h"
#include "core/error.h"
#include "core/seqinfo.h"
#include "pipeline/features/appearance.h"
#include "tests/pipeline/association/mot_replay.h"

namespace {

// key path = value pairs as a YAML document (a.b.c=v -> a: {b: {c: v}}).
std::string to_yaml(const std::map<std::string, std::string>& kv) {
  std::string y;
  std::vector<std::string> open;  // the mappings the previous key opened
  for (const auto& [path, v] : kv) {
    std::vector<std::string> parts;
    for (std::size_t a = 0, b; a <= path.size(); a = b + 1) {
      b = std::min(path.find('.', a), path.size());
      parts.push_back(path.substr(a, b - a));
    }
    std::size_t same = 0;
    while (same + 1 < parts.size() && same < open.size() && open[same] == parts[same]) ++same;
    open.resize(same);
    for (std::size_t i = same; i < parts.size(); ++i) {
      y += std::string(2 * i, ' ') + parts[i] + ":" + (i + 1 < parts.size() ? "\n" : " " + v + "\n");
      if (i + 1 < parts.size()) open.push_back(parts[i]);
    }
  }
  return y;
}

bool is_section(const std::string& name) {
  for (const char* s : {"source", "detector", "features", "tracker", "pipeline", "output", "server", "http", "mqtt", "log"})
    if (name == s) return true;
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  std::map<std::string, std::string> kv;
  double min_score = -1e300;
  bool images = false;
  int first = 1;
  for (; first < argc; ++first) {
    const std::string a = argv[first];
    if (a == "--min-score" && first + 1 < argc) {
      min_score = std::strtod(argv[++first], nullptr);
    } else if (a == "--lifecycle" && first + 1 < argc) {
      kv["tracker.lifecycle"] = argv[++first];
    } else if (a == "--images") {
      images = true;
    } else if (auto eq = a.find('='); eq != std::string::npos) {
      const std::string key = a.substr(0, eq);
      kv[is_section(key.substr(0, key.find('.'))) ? key : "tracker." + key] = a.substr(eq + 1);
    } else {
      break;
    }
  }
  if (first >= argc) {
    std::fprintf(stderr,
                 "usage: tracker_eval [--lifecycle baseline|mdp] [--images] [--min-score S] [key=value ...] SEQ_DIR...\n");
    return 2;
  }
  const bool fps_given = kv.count("tracker.learned.fps") > 0;
  try {
    const cuetrack::FeedConfig feed = cuetrack::parse_config(to_yaml(kv), "tracker_eval").top_feed();
    std::unique_ptr<cuetrack::AppearanceExtractor> extractor;
    if (images) extractor = cuetrack::make_appearance_extractor(feed.features);
    std::printf("%-22s %6s %6s %6s %6s %6s %5s %5s %6s %9s %9s\n", "sequence", "MOTA", "IDF1", "FP", "FN", "IDsw",
                "gtID", "trID", "frames", "us/frame", "feat ms/f");
    long sum_gt = 0, sum_err = 0;
    for (int i = first; i < argc; ++i) {
      const std::string dir = argv[i];
      cuetrack::TrackerConfig cfg = feed.tracker;
      const cuetrack::SeqInfo info = cuetrack::read_seqinfo(dir + "/seqinfo.ini");
      if (!fps_given && info.frame_rate > 0) cfg.learned.fps = info.frame_rate;
      double feat_ms = 0;
      std::function<void(cuetrack::FramePacket&)> prepare;
      if (images) {
        prepare = [&](cuetrack::FramePacket& p) {
          char name[32];
          std::snprintf(name, sizeof name, "/img1/%06d.jpg", p.frame);
          p.image = cv::imread(dir + name);
          if (p.image.empty()) throw cuetrack::InputError(dir + name + ": cannot read the image");
          const auto t0 = std::chrono::steady_clock::now();
          extractor->extract(p.image, p.detections);
          feat_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        };
      }
      const auto r = cuetrack::motcheck::replay(dir, cfg, min_score, prepare);
      const auto s = cuetrack::motcheck::score_mot(dir + "/gt/gt.txt", r.rows);
      sum_gt += s.gt;
      sum_err += s.fp + s.fn + s.idsw;
      const std::string name = dir.substr(dir.find_last_of('/') + 1);
      std::printf("%-22s %6.1f %6.1f %6ld %6ld %6ld %5d %5d %6d %9.1f %9.2f\n", name.c_str(), 100 * s.mota,
                  100 * s.idf1, s.fp, s.fn, s.idsw, s.gt_ids, s.tr_ids, r.frames,
                  1000.0 * (r.scoring_ms + r.association_ms) / r.frames, feat_ms / r.frames);
    }
    if (argc - first > 1) std::printf("%-22s %6.1f\n", "overall MOTA", 100.0 * (1.0 - double(sum_err) / sum_gt));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tracker_eval: %s\n", e.what());
    return 1;
  }
  return 0;
}
