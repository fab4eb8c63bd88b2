// mdp_eval: a tuning aid for the MDP lifecycle (not a test; figures in
// docs/mdp.md come from `cuetrack track` + `cuetrack eval`). Replays
// MOTChallenge public detections, optionally with pixels (--images: the
// optical flow runs and detection features get the colour histogram), and
// prints MOTA / IDF1 with the small scorer of mot_replay.h.
//
//   mdp_eval [--min-score S] [--images] [lifecycle=baseline|mdp] [key=value ...] SEQ_DIR...
#include <cstdio>
#include <cstdlib>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "pipeline/features/appearance.h"
#include "tests/pipeline/association/mot_replay.h"

namespace {

bool set_key(cuetrack::TrackerConfig& c, const std::string& k, const std::string& v) {
  if (k == "lifecycle") return c.lifecycle = v, true;
  if (k == "similarity") return c.similarity = v, true;
  const double d = std::strtod(v.c_str(), nullptr);
#define NUM(field) \
  if (k == #field) { c.field = decltype(c.field)(d); return true; }
  NUM(min_hits) NUM(max_age) NUM(kill_outside_frame) NUM(report_filtered_box) NUM(lost_score_decay)
  NUM(kalman_std_position) NUM(kalman_std_velocity) NUM(iou_weight) NUM(center_weight) NUM(appearance_weight)
  NUM(gate_min_iou) NUM(gate_max_center_dist) NUM(gate_center_growth) NUM(gate_max_height_ratio)
  NUM(gate_min_appearance) NUM(mdp_active_frames) NUM(mdp_accept_min_score) NUM(mdp_track_min_iou)
  NUM(mdp_max_unsupported) NUM(mdp_max_unsupported_no_pixels) NUM(mdp_max_lost) NUM(mdp_birth_max_iou)
  NUM(mdp_flow_grid) NUM(mdp_flow_window) NUM(mdp_flow_levels) NUM(mdp_flow_max_fb_error)
  NUM(mdp_flow_min_reliable) NUM(mdp_flow_max_scale_change)
#undef NUM
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  cuetrack::TrackerConfig cfg;
  double min_score = -1e300;
  bool images = false;
  int first = 1;
  for (; first < argc; ++first) {
    const std::string a = argv[first];
    if (a == "--min-score" && first + 1 < argc) {
      min_score = std::strtod(argv[++first], nullptr);
    } else if (a == "--images") {
      images = true;
    } else if (auto eq = a.find('='); eq != std::string::npos) {
      if (!set_key(cfg, a.substr(0, eq), a.substr(eq + 1))) {
        std::fprintf(stderr, "unknown key %s\n", a.substr(0, eq).c_str());
        return 2;
      }
    } else {
      break;
    }
  }
  if (first >= argc) {
    std::fprintf(stderr, "usage: mdp_eval [--min-score S] [--images] [key=value ...] SEQ_DIR...\n");
    return 2;
  }
  try {
    std::printf("%-16s %6s %6s %6s %6s %6s %5s %5s %6s %9s\n", "sequence", "MOTA", "IDF1", "FP", "FN", "IDsw", "gtID",
                "trID", "frames", "us/frame");
    long sum_gt = 0, sum_err = 0;
    for (int i = first; i < argc; ++i) {
      const std::string dir = argv[i];
      std::function<void(cuetrack::FramePacket&)> prepare;
      cuetrack::ColorHistogramExtractor extractor{cuetrack::FeaturesConfig{}};
      if (images) {
        prepare = [&](cuetrack::FramePacket& p) {
          char name[32];
          std::snprintf(name, sizeof name, "/img1/%06d.jpg", p.frame);
          p.image = cv::imread(dir + name);
          if (p.image.empty()) throw cuetrack::InputError(dir + name + ": cannot read the image");
          extractor.extract(p.image, p.detections);
        };
      }
      const auto r = cuetrack::motcheck::replay(dir, cfg, min_score, prepare);
      const auto s = cuetrack::motcheck::score_mot(dir + "/gt/gt.txt", r.rows);
      sum_gt += s.gt;
      sum_err += s.fp + s.fn + s.idsw;
      const std::string name = dir.substr(dir.find_last_of('/') + 1);
      std::printf("%-16s %6.1f %6.1f %6ld %6ld %6ld %5d %5d %6d %9.1f\n", name.c_str(), 100 * s.mota, 100 * s.idf1,
                  s.fp, s.fn, s.idsw, s.gt_ids, s.tr_ids, r.frames, 1000.0 * (r.scoring_ms + r.association_ms) / r.frames);
    }
    if (argc - first > 1) std::printf("%-16s %6.1f\n", "overall MOTA", 100.0 * (1.0 - double(sum_err) / sum_gt));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mdp_eval: %s\n", e.what());
    return 1;
  }
  return 0;
}
