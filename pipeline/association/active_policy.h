// The MDP's Active policy (Xiang, Alahi, Savarese, "Learning to Track",
// ICCV 2015): a logistic model on detection features, learned per detector
// family by training/active_policy.py (models/active/<family>.json), that
// decides whether an Active target becomes Tracked. docs/mdp.md, "The
// learned Active policy".
//
// Per frame, begin_frame() ranks the frame's detections: it adds their
// scores to the source's online score window and computes every detection's
// features and probability. The tracker keeps the mean probability of an
// Active target's frames and asks accept() at its decision frame.
//
// Features (kFeatureNames; the same definitions as the trainer's
// frame_features): the score's quantile among the last `quantile_window`
// scores of the source (this frame's included; (#lower + #equal / 2) / n),
// the raw score, log(height / image height), log(width / height),
// bottom / image height, the largest IoU with another detection of the
// frame, the largest IoU with a higher-scoring one, the largest IoU with a
// detection of the previous frame. A model uses the subset it names.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "pipeline/frame.h"

namespace cuetrack {

class ActivePolicy {
 public:
  static constexpr std::size_t kFeatureCount = 8;
  static const std::array<const char*, kFeatureCount> kFeatureNames;
  using Features = std::array<double, kFeatureCount>;

  // Reads a policy file. Throws InputError naming the file and the key at
  // fault ("models/active/dpm.json: key 'weights': 3 values, 'features' has 4").
  static ActivePolicy load(const std::string& path);

  // The model on one feature vector (all kFeatureCount values, in
  // kFeatureNames order; those the model does not name are ignored).
  double probability(const Features& f) const;
  bool accept(double mean_probability) const { return mean_probability >= threshold_; }

  // One frame of the source (frame numbers increasing; `height` the image
  // height). Detections with a non-finite score or an empty box take no part
  // (probability 0).
  void begin_frame(const std::vector<Detection>& dets, int height, int frame);
  // After begin_frame: detection j of that frame.
  double probability(std::size_t j) const { return prob_[j]; }
  const Features& features(std::size_t j) const { return feat_[j]; }
  // Forget the source (score window, previous frame).
  void reset();
  // The online state (score window, previous frame's boxes) appended to
  // `out`, and back (identities across restarts: tracker_snapshot.h).
  // restore_state throws InputError when the values do not fit.
  void save_state(std::vector<double>& out) const;
  void restore_state(const double* data, std::size_t n);

  const std::string& family() const { return family_; }
  const std::string& path() const { return path_; }
  double threshold() const { return threshold_; }
  const std::vector<std::string>& feature_names() const { return names_; }

 private:
  double quantile(double s) const;

  std::string path_, family_;
  std::vector<std::string> names_;
  std::vector<std::size_t> index_;  // model feature k -> kFeatureNames index
  std::vector<double> mean_, scale_, weights_;
  double bias_ = 0, threshold_ = 0.5;
  std::size_t window_ = 4096;

  // Online state, buffers reused.
  std::vector<double> ring_;    // the last window_ scores, oldest at head_ once full
  std::size_t head_ = 0;
  std::vector<double> sorted_;  // the same scores, ascending
  std::vector<Box> prev_, cur_;  // boxes of the previous / this frame
  int prev_frame_ = -1;
  std::vector<double> scores_;
  std::vector<char> used_;
  std::vector<Features> feat_;
  std::vector<double> prob_;
};

// detector.family -> the Active policy file (docs/mdp.md, "The learned Active
// policy"). `family`: auto | none | a family name (acf, dpm, frcnn, builtin,
// generic, or any <name> with <dir>/<name>.json) | a path to a policy file
// (contains '/' or ends in .json). auto picks the name from the detector
// (builtin -> builtin, darknet -> generic) or, for a det file in a
// MOTChallenge folder, from the folder's name (-DPM -> dpm, -FRCNN ->
// frcnn, -SDP -> sdp, other MOT16/17/20 -> generic, MOT15 names -> acf),
// else generic; a name auto picked without a file falls back to generic
// (the built-in detector has no trained policy). Throws InputError naming
// detector.family for an explicit name or path without a file.
struct ActivePolicyChoice {
  std::string path;    // "" = none
  std::string family;  // the family named or picked
  std::string why;     // how it was picked, for the log
};
ActivePolicyChoice choose_active_policy(const std::string& family, const std::string& detector_kind,
                                        const std::string& det_file, const std::string& dir);

}  // namespace cuetrack
