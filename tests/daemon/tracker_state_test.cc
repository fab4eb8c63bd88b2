#include "daemon/tracker_state.h"

#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "pipeline/detection/detector.h"
#include "tests/support/fake_clock.h"
#include "pipeline/features/appearance.h"

using namespace cuetrack;
namespace fs = std::filesystem;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("cuetrack_state_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A live source of `n` empty 320x240 frames numbered 1..n.
class FakeLive final : public FrameSource {
 public:
  explicit FakeLive(bool live = true) : live_(live) {}
  bool read(FramePacket& p) override {
    p.frame = ++n_;
    p.width = 320, p.height = 240;
    return n_ <= 5;
  }
  bool live() const override { return live_; }
  double fps() const override { return 30; }
  std::string describe() const override { return "fake"; }

 private:
  bool live_;
  int n_ = 0;
};

// One frame through a fresh tracker: a target with a feature of `dim` values, reported tracked.
TrackerSnapshot snapshot_with_features(const TrackerConfig& c, std::size_t dim, const std::string& source) {
  auto t = make_tracker(c);
  FramePacket p;
  p.frame = 7;
  p.width = 320, p.height = 240;
  std::vector<float> f(dim, 0.0f);
  f[0] = 1;
  p.detections = {Detection{Box{40, 40, 30, 80}, 0.9, f}};
  t->update(p);
  TrackerSnapshot s = t->snapshot();
  s.source = source;
  return s;
}

// A feed with histogram features whose tracker reports a target at once,
// and the final snapshot of feed "cam" it would take: one such target, with
// the feed's fingerprint.
struct FeedWithSnapshot {
  FeedConfig cfg;
  std::size_t dim = 0;  // the features' size
  TrackerSnapshot snapshot;
};
FeedWithSnapshot feed_with_snapshot() {
  FeedWithSnapshot f;
  f.cfg.features.kind = "histogram";
  f.cfg.tracker.baseline.min_hits = 1;
  f.dim = make_appearance_extractor(f.cfg.features)->dimension();
  f.snapshot = snapshot_with_features(f.cfg.tracker, f.dim, "cam");
  f.snapshot.config = state_fingerprint(f.cfg, f.dim);
  f.snapshot.final = true;
  return f;
}

PipelineStages stages(const std::string& name, const FeaturesConfig& fc, const TrackerConfig& tc, bool live = true) {
  PipelineStages st;
  st.name = name;
  st.source = std::make_unique<FakeLive>(live);
  st.features = make_appearance_extractor(fc);
  st.tracker = make_tracker(tc);
  return st;
}

}  // namespace

TEST(TrackerState, TheStateDirectoryComesFromTheFlagThenTheKeyThenSystemd) {
  StateConfig c;
  std::string why;
  ::setenv("STATE_DIRECTORY", "/var/lib/cuetrack:/var/lib/other", 1);
  EXPECT_EQ(resolve_state_dir("/flag", c, &why), "/flag");
  EXPECT_EQ(why, "--state-dir");
  c.dir = "/key";
  EXPECT_EQ(resolve_state_dir("", c, &why), "/key");
  c.dir = "";
  EXPECT_EQ(resolve_state_dir("", c, &why), "/var/lib/cuetrack");
  EXPECT_EQ(why, "$STATE_DIRECTORY");
  c.dir = "none";
  EXPECT_EQ(resolve_state_dir("", c, &why), "");
  EXPECT_EQ(resolve_state_dir("/flag", c), "/flag");
  ::unsetenv("STATE_DIRECTORY");
  c.dir = "";
  EXPECT_EQ(resolve_state_dir("", c, &why), "");
  EXPECT_EQ(why, "no --state-dir, state.dir or $STATE_DIRECTORY");
}

TEST(TrackerState, SnapshotFilesAreNamedByTheFeedAndNeverShared) {
  EXPECT_EQ(snapshot_path("/s", "gate-cam_2.left"), "/s/gate-cam_2.left.snapshot");
  const std::string a = snapshot_path("/s", "gate cam"), b = snapshot_path("/s", "gate_cam"), c = snapshot_path("/s", "gate/cam");
  EXPECT_EQ(a.rfind("/s/gate_cam-", 0), 0u) << a;
  EXPECT_NE(a, b);
  EXPECT_NE(a, c);
  EXPECT_EQ(fs::path(snapshot_path("/s", "../x")).parent_path(), "/s") << "never outside the state directory";
  EXPECT_EQ(fs::path(snapshot_path("/s", "..")).parent_path(), "/s");
}

// The final snapshot is written before write_final returns and wins over
// a periodic one still waiting; periodic snapshots come at the interval, on
// the writer's clock.
TEST(TrackerState, WriterWritesPeriodicallyAndTheFinalOneLast) {
  testing_util::FakeClock clock;
  const fs::path dir = scratch("writer");
  const std::string path = (dir / "cam.snapshot").string();
  TrackerConfig c;
  c.baseline.min_hits = 1;
  auto t = make_tracker(c);
  FramePacket p;
  p.width = 320, p.height = 240;
  {
    SnapshotWriter w(path, "cam", "fp", 0.05, clock);
    std::vector<int> taken;
    for (int f = 1; f <= 40; ++f) {
      p.frame = f;
      p.detections = {Detection{Box{40.0 + f, 40, 30, 80}, 0.9, {}}};
      t->update(p);
      clock.advance(std::chrono::milliseconds(5));
      if (w.after_update(*t)) taken.push_back(f);
    }
    EXPECT_EQ(taken, (std::vector<int>{10, 20, 30, 40})) << "every 50 ms at 5 ms a frame";
    for (int i = 0; i < 500 && w.written() == 0; ++i) usleep(10000);  // the writer thread's first periodic one
    ASSERT_GE(w.written(), 1u);
    w.write_final(*t);
    EXPECT_GE(w.written(), 2u);
    const TrackerSnapshot s = read_snapshot_file(path);
    EXPECT_TRUE(s.final);
    EXPECT_EQ(s.last_frame, 40);
    EXPECT_EQ(s.source, "cam");
    EXPECT_EQ(s.config, "fp");
    EXPECT_EQ(s.targets.size(), 1u);
    EXPECT_GE(s.id_reserve, 16);
    EXPECT_EQ(s.saved_unix_ms, clock.unix_ms()) << "stamped by the writer's clock";
  }
  EXPECT_TRUE(read_snapshot_file(path).final) << "nothing written after the final snapshot";
  // A path that cannot be written: counted, the tracker goes on.
  SnapshotWriter bad((dir / "absent" / "x.snapshot").string(), "cam", "fp", 0.05);
  bad.write_final(*t);
  EXPECT_EQ(bad.failures(), 1u);
  EXPECT_EQ(bad.written(), 0u);
}

// A restore that fits: targets back, frame numbers after the snapshot's; a
// snapshot whose features do not fit the extractor, or of another feed, or
// from a finite source: ids only, nothing, nothing.
TEST(TrackerState, PrepareRestoresWhatFitsAndOnlyTheIdsOtherwise) {
  const fs::path dir = scratch("prepare");
  FeedWithSnapshot feed = feed_with_snapshot();
  const FeedConfig& cfg = feed.cfg;
  const std::size_t dim = feed.dim;
  TrackerSnapshot& s = feed.snapshot;
  std::atomic<bool> stop{false};
  s.saved_unix_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                        std::chrono::system_clock::now().time_since_epoch())
                        .count();
  write_snapshot_file(snapshot_path(dir.string(), "cam"), s);
  {
    PipelineStages st = stages("cam", cfg.features, cfg.tracker);
    prepare_feed_state(st, cfg, dir.string(), StateConfig{}, stop);
    EXPECT_EQ(st.tracker->snapshot().targets.size(), 1u);
    FramePacket p;
    ASSERT_TRUE(st.source->read(p));
    EXPECT_EQ(p.frame, 8) << "after the snapshot's last frame 7";
  }

  TrackerSnapshot other = snapshot_with_features(cfg.tracker, dim + 1, "cam");
  other.config = s.config;
  other.saved_unix_ms = s.saved_unix_ms;
  other.next_public_id = 9;
  other.final = true;
  write_snapshot_file(snapshot_path(dir.string(), "cam"), other);
  {
    PipelineStages st = stages("cam", cfg.features, cfg.tracker);
    prepare_feed_state(st, cfg, dir.string(), StateConfig{}, stop);
    const TrackerSnapshot now = st.tracker->snapshot();
    EXPECT_TRUE(now.targets.empty()) << "features of another size: no target";
    EXPECT_EQ(now.next_public_id, 9) << "but the ids go on";
    FramePacket p;
    ASSERT_TRUE(st.source->read(p));
    EXPECT_EQ(p.frame, 1) << "no offset without targets";
  }

  write_snapshot_file(snapshot_path(dir.string(), "cam"), s);
  {
    PipelineStages st = stages("cam", cfg.features, cfg.tracker, /*live=*/false);
    prepare_feed_state(st, cfg, dir.string(), StateConfig{}, stop);
    EXPECT_TRUE(st.tracker->snapshot().targets.empty()) << "a file replays from its first frame";
    EXPECT_EQ(st.tracker->snapshot().next_public_id, 1);
  }
  {
    PipelineStages st = stages("door", cfg.features, cfg.tracker);
    fs::copy_file(snapshot_path(dir.string(), "cam"), snapshot_path(dir.string(), "door"));
    prepare_feed_state(st, cfg, dir.string(), StateConfig{}, stop);
    EXPECT_EQ(st.tracker->snapshot().next_public_id, 1) << "another feed's snapshot is refused";
    EXPECT_TRUE(fs::exists(snapshot_path(dir.string(), "door") + ".refused"));
    EXPECT_FALSE(fs::exists(snapshot_path(dir.string(), "door")));
  }
  fs::remove_all(dir.parent_path());
}

// A snapshot restores its targets up to state.max_age_s old, on the clock the
// feed runs on; one a millisecond older restores the ids only.
TEST(TrackerState, TargetsComeBackFromASnapshotAtMostMaxAgeOld) {
  const fs::path dir = scratch("max_age");
  testing_util::FakeClock clock;
  FeedWithSnapshot feed = feed_with_snapshot();
  const FeedConfig& cfg = feed.cfg;
  TrackerSnapshot& s = feed.snapshot;
  std::atomic<bool> stop{false};
  s.saved_unix_ms = clock.unix_ms();
  s.next_public_id = 5;
  StateConfig state;
  state.max_age_s = 10;
  auto restored = [&] {
    write_snapshot_file(snapshot_path(dir.string(), "cam"), s);
    PipelineStages st = stages("cam", cfg.features, cfg.tracker);
    prepare_feed_state(st, cfg, dir.string(), state, stop, clock);
    const TrackerSnapshot now = st.tracker->snapshot();
    EXPECT_EQ(now.next_public_id, 5) << "the ids go on either way";
    return now.targets.size();
  };
  clock.advance(std::chrono::seconds(10));
  EXPECT_EQ(restored(), 1u) << "10 s old";
  clock.advance(std::chrono::milliseconds(1));
  EXPECT_EQ(restored(), 0u) << "10.001 s old";
  fs::remove_all(dir.parent_path());
}
