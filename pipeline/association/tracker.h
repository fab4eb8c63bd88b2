// The association stage: a Tracker turns each frame's detections into
// identities (p.tracks) and reports the tracks that ended (p.ended).
//
// Seams: make_tracker() picks the lifecycle (`lifecycle`: baseline or mdp)
// and the similarity (`similarity`: handcrafted or learned), each from one
// registry that validation reads too. Both are plain string keys so a config
// file can switch them without code changes elsewhere.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/clock.h"
#include "core/options.h"
#include "pipeline/association/baseline_params.h"
#include "pipeline/association/mdp_params.h"
#include "pipeline/association/tracker_snapshot.h"
#include "pipeline/frame.h"
#include "pipeline/targets/kalman.h"
#include "pipeline/scoring/learned_similarity.h"
#include "pipeline/scoring/similarity.h"

namespace cuetrack {

// The lifecycles and similarities make_tracker / make_similarity know (one registry each).
std::vector<std::string> tracker_lifecycles();
std::vector<std::string> tracker_similarities();

// Every threshold and duration of the tracker; durations are in frames. Keys
// are "tracker.<key>" in errors and config files, each implementation's in its
// own section (tracker.mdp.max_lost, tracker.learned.fps, ...): the option
// structs are the parameters the implementations read. Reference:
// docs/config.md. The flat spellings of older releases (tracker.mdp_max_lost,
// tracker.learned_fps, ...) are still read, with a warning.
struct TrackerConfig {
  std::string lifecycle = "baseline";
  std::string similarity = "handcrafted";
  // Both lifecycles.
  bool kill_outside_frame = true;
  bool report_filtered_box = true;
  double lost_score_decay = 0.9;
  int history_length = 30;
  double feature_momentum = 0.9;
  KalmanParams kalman;
  // One section per implementation.
  BaselineParams baseline;
  MdpParams mdp;
  HandcraftedParams handcrafted;
  LearnedParams learned;

  template <class V>
  void visit(V& v) {
    v.field("lifecycle", lifecycle, Choices{tracker_lifecycles()},
            "the target lifecycle: `baseline` (SORT-like, docs/tracker.md) or `mdp` (Active/Tracked/Lost/Inactive "
            "with optical flow, docs/mdp.md)");
    v.field("similarity", similarity, Choices{tracker_similarities()},
            "the target-detection similarity: `handcrafted` (docs/tracker.md) or `learned` (docs/learned-model.md)");
    v.field("kill_outside_frame", kill_outside_frame,
            "a coasting target whose predicted box left the image ends (when the frame size is known)");
    v.field("report_filtered_box", report_filtered_box, "report the Kalman-corrected box (else the raw detection)");
    v.field("lost_score_decay", lost_score_decay, closed(0, 1),
            "reported score of a Lost target decays by this per missed frame");
    v.field("history_length", history_length, closed(1, 10000),
            "observations (box, score, feature, frame) kept per target");
    v.field("feature_momentum", feature_momentum, right_open(0, 1),
            "running-mean appearance: m * old + (1 - m) * new");
    // The last argument: the old flat spelling's prefix (tracker.kalman_std_position, tracker.min_hits).
    v.section("kalman", kalman, true, "kalman_");
    v.section("baseline", baseline, lifecycle == "baseline", "");
    v.section("mdp", mdp, lifecycle == "mdp", "mdp_");
    v.section("handcrafted", handcrafted, true, "");  // the learned pre-filter shares its growth and height gates
    v.section("learned", learned, similarity == "learned", "learned_");
  }
  bool operator==(const TrackerConfig&) const = default;
};

// Throws InputError naming the first bad key ("tracker.baseline.max_age: must be >= 1, got 0").
void validate(const TrackerConfig& cfg);

class Tracker {
 public:
  virtual ~Tracker();
  // One frame, in increasing frame order, from one thread at a time. Reads
  // p.detections (filtered by the detector stage; `feature` filled when the
  // frame has pixels); replaces p.tracks and p.ended; records the time spent
  // into p.stage_ms[Scoring] and p.stage_ms[Association]. Throws InputError
  // when frame numbers do not increase within a segment (p.segment); a new
  // segment starts them over, after the caller ended every target with
  // finish() (Pipeline does; ids keep growing).
  virtual void update(FramePacket& p) = 0;
  // End of stream: every remaining track ends, appended to last.ended
  // (`last` is the packet of the last frame, already passed to update()).
  virtual void finish(FramePacket& last) = 0;

  // Identities across restarts (tracker_snapshot.h; docs/faults.md). The
  // state after the last update(): live targets with their histories and
  // lifecycle state, the id counters, the frame clock. Cheap enough to take
  // between two frames (copies, no I/O); source and config are the caller's.
  virtual TrackerSnapshot snapshot() const = 0;
  // Before the first update(): go on from `s` as if its frames had run here.
  // The next packet must be segment 0 with a frame above s.last_frame (the
  // daemon offsets a restarted source's numbers). The id counters only rise
  // (a snapshot without targets restores ids alone). Throws InputError when
  // `s` is another lifecycle's, or its extra state does not fit this tracker.
  virtual void restore(const TrackerSnapshot& s) = 0;

  // The clock the tracker times its sub-steps on (p.stage_ms[Scoring]):
  // steady_clock() until the pipeline runner gives it its own
  // (PipelineStages::clock), so a test's fake clock (tests/support/
  // fake_clock.h) drives the stage times. A tracker that wraps another
  // passes it on. Before the first update().
  virtual void set_clock(const Clock& c) { stage_clock_ = &c; }
  const Clock& stage_clock() const { return *stage_clock_; }

 private:
  const Clock* stage_clock_ = &steady_clock();
};

// similarity: learned — the model file and the fallback model for pairs without appearance ("" = none).
inline std::string learned_model_path(const TrackerConfig& cfg) { return learned_model_path(cfg.learned); }
inline std::string learned_model_no_appearance_path(const TrackerConfig& cfg) {
  return learned_model_no_appearance_path(cfg.learned);
}

// The similarity named by cfg.similarity. Throws InputError on an unknown name.
std::unique_ptr<Similarity> make_similarity(const TrackerConfig& cfg);

// Validates cfg and builds the tracker named by cfg.lifecycle.
std::unique_ptr<Tracker> make_tracker(const TrackerConfig& cfg);

}  // namespace cuetrack
