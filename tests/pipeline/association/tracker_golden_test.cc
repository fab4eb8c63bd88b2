// Golden replays: the committed detection file golden/scene_det.txt (made by
// make_golden_scene.py) through the real pipeline runner and make_tracker,
// every reported track and every end compared with a committed dump, so any
// change to association shows as a diff:
//   - the baseline (SORT-like lifecycle, hand-crafted similarity);
//   - the product default (MDP + hand-crafted similarity);
//   - the full model (MDP + learned A+M+I; without pixels its pairs use the
//     committed pixel-free fallback target_MI.ctw). The full model with pixels
//     and the CNN has its own golden (mdp_tracker_cue_test.cc, mdp_learned_scene.txt).
// After an intended change of a tracker or the models, regenerate with
//   CUETRACK_UPDATE_GOLDEN=1 build/tests/association_test --gtest_filter='TrackerGolden.*'
// and review the diff of tests/pipeline/association/golden/.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "core/mot_format.h"
#include "pipeline/association/tracker.h"
#include "tests/support/pipeline_harness.h"

namespace cuetrack {
namespace {

const std::string kGolden = std::string(CUETRACK_SOURCE_DIR) + "/tests/pipeline/association/golden/";

std::string models_dir() {
  const char* e = std::getenv("CUETRACK_MODELS_DIR");
  return e ? e : std::string(CUETRACK_SOURCE_DIR) + "/models";
}

// frame,id,state,x,y,w,h,score per reported track; end,frame,id,first,last,length per
// ended track; finish,... for the tracks the end of stream ends.
std::string replay(const TrackerConfig& cfg) {
  const auto rows = read_mot_file(kGolden + "scene_det.txt");
  testing_util::VectorSink sink;
  const RunSummary s = testing_util::run_pipeline(
      testing_util::harness_stages(testing_util::packets_from_mot(rows, 640, 480), make_tracker(cfg), sink, "scene"));
  std::ostringstream out;
  char buf[256];
  for (const FramePacket& p : sink.packets()) {
    for (const TrackOutput& t : p.tracks) {
      std::snprintf(buf, sizeof buf, "%d,%d,%d,%.17g,%.17g,%.17g,%.17g,%.17g\n", p.frame, t.id, int(t.state), t.box.x,
                    t.box.y, t.box.w, t.box.h, t.score);
      out << buf;
    }
    for (const TrackEnd& e : p.ended)
      out << "end," << p.frame << ',' << e.id << ',' << e.first_frame << ',' << e.last_frame << ',' << e.length << '\n';
  }
  if (const auto f = sink.finished())
    for (const TrackEnd& e : f->ended)
      out << "finish," << e.id << ',' << e.first_frame << ',' << e.last_frame << ',' << e.length << '\n';
  EXPECT_EQ(s.frames, 150);
  return out.str();
}

// Tracked identities of a dump that lasted at least `min_frames`.
int lasting_tracks(const std::string& dump, int min_frames) {
  std::istringstream in(dump);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    int id, first, last, length;
    if (std::sscanf(line.c_str(), "finish,%d,%d,%d,%d", &id, &first, &last, &length) == 4 ||
        std::sscanf(line.c_str(), "end,%*d,%d,%d,%d,%d", &id, &first, &last, &length) == 4)
      n += length >= min_frames;
  }
  return n;
}

void check_golden(const std::string& name, const TrackerConfig& cfg) {
  const std::string a = replay(cfg);
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a, replay(cfg)) << "two runs differ";
  // The scene has six people, five of them in view for 100 frames and more.
  EXPECT_GE(lasting_tracks(a, 40), 4) << name << " lost the scene's people";
  const std::string path = kGolden + name;
  if (const char* up = std::getenv("CUETRACK_UPDATE_GOLDEN"); up && std::string(up) == "1") {
    std::ofstream(path, std::ios::binary) << a;
    GTEST_SKIP() << "golden rewritten: " << path;
  }
  std::ifstream in(path, std::ios::binary);
  ASSERT_TRUE(in) << "missing " << path << " (regenerate: see the top of this file)";
  std::stringstream g;
  g << in.rdbuf();
  const std::string want = g.str();
  if (a == want) return;
  std::istringstream ia(a), iw(want);
  std::string la, lw;
  int line = 1;
  for (; std::getline(ia, la) && std::getline(iw, lw); ++line)
    if (la != lw) break;
  ADD_FAILURE() << name << ": the replay differs from the golden at line " << line << "\n  golden: " << lw
                << "\n  now:    " << la << "\n(an intended change of association: regenerate, see the top of this file)";
}

TrackerConfig baseline_cfg() {
  TrackerConfig c;
  c.lifecycle = "baseline";
  c.similarity = "handcrafted";
  return c;
}

TrackerConfig mdp_handcrafted_cfg() {
  TrackerConfig c;
  c.lifecycle = "mdp";
  c.similarity = "handcrafted";
  return c;
}

TrackerConfig full_cfg() {
  TrackerConfig c;
  c.lifecycle = "mdp";
  c.similarity = "learned";
  c.learned.model_dir = models_dir();
  c.learned.cues = "AMI";
  c.learned.variant = "lstm";
  c.learned.fps = 25;
  return c;
}

TEST(TrackerGolden, Baseline) { check_golden("baseline_scene.txt", baseline_cfg()); }

TEST(TrackerGolden, MdpHandcrafted) { check_golden("mdp_handcrafted_scene.txt", mdp_handcrafted_cfg()); }

TEST(TrackerGolden, FullModel) {
  const std::string dir = models_dir();
  if (!std::filesystem::exists(dir + "/target_AMI.ctw") || !std::filesystem::exists(dir + "/target_MI.ctw"))
    GTEST_SKIP() << "no trained models in " << dir;
  if (std::getenv("CUETRACK_MODELS_DIR")) GTEST_SKIP() << "the golden file is for the default models/";
  check_golden("full_scene.txt", full_cfg());
}

// The goldens see association: one changed association parameter, on each
// lifecycle, changes the replay.
TEST(TrackerGolden, AChangeOfAssociationChangesTheReplay) {
  TrackerConfig b = baseline_cfg();
  const std::string base = replay(b);
  b.baseline.max_age += 3;
  EXPECT_NE(replay(b), base);
  TrackerConfig m = mdp_handcrafted_cfg();
  const std::string mdp = replay(m);
  m.mdp.track_min_iou = 0.7;
  EXPECT_NE(replay(m), mdp);
}

}  // namespace
}  // namespace cuetrack
