// learned_eval: replays MOTChallenge public detections through the baseline
// lifecycle with the learned similarity (A+M+I, docs/learned-model.md) and
// prints MOTA / IDF1 (an evaluation aid; figures go to docs/learned-model.md).
//
//   learned_eval [--images] [--models DIR] [--min-score S] [key=value ...] SEQ_DIR...
// --images loads SEQ_DIR/img1/NNNNNN.jpg and fills the features with the
// project CNN (DIR/appearance_cnn_b1.onnx); without it the pairs have no
// appearance and go to the model without A. learned_fps is taken from each
// sequence's seqinfo.ini. Keys: similarity (0 = handcrafted, for comparison)
// and the numeric TrackerConfig fields below.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/seqinfo.h"
#include "pipeline/features/cnn_appearance.h"
#include "tests/pipeline/association/mot_replay.h"

namespace {

bool set_key(cuetrack::TrackerConfig& c, const std::string& k, const std::string& v) {
  const double d = std::strtod(v.c_str(), nullptr);
#define NUM(field) \
  if (k == #field) { c.field = decltype(c.field)(d); return true; }
  NUM(min_hits) NUM(max_age) NUM(second_stage) NUM(second_stage_min_iou) NUM(kill_outside_frame)
  NUM(report_filtered_box) NUM(history_length) NUM(gate_center_growth) NUM(gate_max_height_ratio)
  NUM(learned_window) NUM(learned_min_prob) NUM(learned_prefilter) NUM(learned_gate_min_iou)
  NUM(learned_gate_max_center_dist)
#undef NUM
  if (k == "similarity") return c.similarity = v, true;
  if (k == "learned_cues") return c.learned_cues = v, true;
  if (k == "learned_variant") return c.learned_variant = v, true;
  if (k == "learned_model") return c.learned_model = v, true;
  if (k == "learned_model_no_appearance") return c.learned_model_no_appearance = v, true;
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  cuetrack::TrackerConfig cfg;
  cfg.similarity = "learned";
  std::string models = std::string(CUETRACK_SOURCE_DIR) + "/models";
  double min_score = -1e300;
  bool images = false;
  int first = 1;
  for (; first < argc; ++first) {
    const std::string a = argv[first];
    if (a == "--min-score" && first + 1 < argc) min_score = std::strtod(argv[++first], nullptr);
    else if (a == "--models" && first + 1 < argc) models = argv[++first];
    else if (a == "--images") images = true;
    else if (a.find('=') != std::string::npos) {
      if (!set_key(cfg, a.substr(0, a.find('=')), a.substr(a.find('=') + 1))) {
        std::fprintf(stderr, "learned_eval: unknown key %s\n", a.c_str());
        return 2;
      }
    } else break;
  }
  if (first >= argc) {
    std::fprintf(stderr, "usage: learned_eval [--images] [--models DIR] [--min-score S] [key=value ...] SEQ_DIR...\n");
    return 2;
  }
  cfg.learned_model_dir = models;
  try {
    std::unique_ptr<cuetrack::CnnAppearanceExtractor> cnn;
    if (images) {
      cuetrack::FeaturesConfig fc;
      fc.kind = "cnn";
      fc.model = models + "/appearance_cnn_b1.onnx";  // the one kept in git
      cnn = std::make_unique<cuetrack::CnnAppearanceExtractor>(fc);
    }
    std::printf("%-22s %6s %6s %6s %6s %6s %5s %5s %6s %9s %9s\n", "sequence", "MOTA", "IDF1", "FP", "FN", "IDsw",
                "gtID", "trID", "frames", "us/frame", "cnn ms/f");
    long sum_gt = 0, sum_err = 0;
    for (int i = first; i < argc; ++i) {
      const std::string dir = argv[i];
      const cuetrack::SeqInfo info = cuetrack::read_seqinfo(dir + "/seqinfo.ini");
      cuetrack::TrackerConfig c = cfg;
      if (info.frame_rate > 0) c.learned_fps = info.frame_rate;
      double cnn_ms = 0;
      std::function<void(cuetrack::FramePacket&)> prepare;
      if (images) {
        prepare = [&](cuetrack::FramePacket& p) {
          char name[32];
          std::snprintf(name, sizeof name, "/img1/%06d.jpg", p.frame);
          p.image = cv::imread(dir + name);
          if (p.image.empty()) throw cuetrack::InputError(dir + name + ": cannot read the image");
          const auto t0 = std::chrono::steady_clock::now();
          cnn->extract(p.image, p.detections);
          cnn_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        };
      }
      const auto r = cuetrack::motcheck::replay(dir, c, min_score, prepare);
      const auto s = cuetrack::motcheck::score_mot(dir + "/gt/gt.txt", r.rows);
      sum_gt += s.gt;
      sum_err += s.fp + s.fn + s.idsw;
      const std::string name = dir.substr(dir.find_last_of('/') + 1);
      std::printf("%-22s %6.1f %6.1f %6ld %6ld %6ld %5d %5d %6d %9.1f %9.2f\n", name.c_str(), 100 * s.mota,
                  100 * s.idf1, s.fp, s.fn, s.idsw, s.gt_ids, s.tr_ids, r.frames,
                  1000.0 * (r.scoring_ms + r.association_ms) / r.frames, cnn_ms / r.frames);
    }
    if (argc - first > 1) std::printf("%-22s %6.1f\n", "overall MOTA", 100.0 * (1.0 - double(sum_err) / sum_gt));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "learned_eval: %s\n", e.what());
    return 1;
  }
  return 0;
}
