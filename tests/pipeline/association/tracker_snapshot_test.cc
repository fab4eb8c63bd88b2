#include "pipeline/association/tracker_snapshot.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <set>

#include "core/error.h"
#include "core/mot_format.h"
#include "pipeline/association/mdp_tracker.h"
#include "pipeline/association/tracker.h"
#include "tests/support/input_error.h"

using namespace cuetrack;
using cuetrack::testing::kNoInputError;
using cuetrack::testing::message_of;
namespace fs = std::filesystem;

namespace {

TrackerSnapshot sample() {
  TrackerSnapshot s;
  s.source = "gate cam";
  s.lifecycle = "mdp";
  s.config = "mdp handcrafted histogram";
  s.saved_unix_ms = 1765680000123;
  s.final = true;
  s.next_id = 42;
  s.next_public_id = 7;
  s.id_reserve = 12;
  s.last_frame = 900;
  s.frames_seen = 850;
  s.extra = {1, 2.5, -3};
  for (int k = 0; k < 3; ++k) {
    TargetSnapshot t;
    t.id = 10 + k;
    t.public_id = k == 1 ? 0 : 4 + k;
    t.state = 2;
    t.extra = {0.5 * k, 7};
    t.kalman.mean << 100 + k, 200, 0.4, 180, 1, 0, 0, 0;
    t.kalman.cov(2, 5) = 0.25 * k;
    t.predicted = {10.5, 20, 72, 180};
    t.feature = {0.5f, -0.25f, 0.125f};
    for (int f = 890; f <= 900; f += 5) t.history.push_back({f, Box{1.0 * f, 2, 3, 4}, 0.9, {0.1f, 0.2f}});
    t.birth_frame = 880, t.last_seen_frame = 900, t.hits = 7, t.hit_streak = 3, t.time_since_update = 0;
    t.age = 20, t.first_tracked_frame = 882, t.last_tracked_frame = 900, t.tracked_frames = 15, t.score = 0.75;
    s.targets.push_back(t);
  }
  return s;
}

std::string error_of(std::string_view bytes) {
  return message_of([&] { decode_snapshot(bytes, "s.snap"); });
}

}  // namespace

TEST(TrackerSnapshot, RoundTripKeepsEveryField) {
  const TrackerSnapshot a = sample();
  const TrackerSnapshot b = decode_snapshot(encode_snapshot(a), "s.snap");
  EXPECT_EQ(b.source, a.source);
  EXPECT_EQ(b.lifecycle, a.lifecycle);
  EXPECT_EQ(b.config, a.config);
  EXPECT_EQ(b.saved_unix_ms, a.saved_unix_ms);
  EXPECT_TRUE(b.final);
  EXPECT_EQ(b.next_id, 42);
  EXPECT_EQ(b.next_public_id, 7);
  EXPECT_EQ(b.id_reserve, 12);
  EXPECT_EQ(b.last_frame, 900);
  EXPECT_EQ(b.frames_seen, 850);
  EXPECT_EQ(b.extra, a.extra);
  ASSERT_EQ(b.targets.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    const TargetSnapshot &x = a.targets[k], &y = b.targets[k];
    EXPECT_EQ(y.id, x.id);
    EXPECT_EQ(y.public_id, x.public_id);
    EXPECT_EQ(y.extra, x.extra);
    EXPECT_EQ(y.state, x.state);
    EXPECT_EQ(y.kalman.mean, x.kalman.mean);
    EXPECT_EQ(y.kalman.cov, x.kalman.cov);
    EXPECT_EQ(y.predicted.x, x.predicted.x);
    EXPECT_EQ(y.feature, x.feature);
    ASSERT_EQ(y.history.size(), x.history.size());
    for (std::size_t i = 0; i < x.history.size(); ++i) {
      EXPECT_EQ(y.history[i].frame, x.history[i].frame);
      EXPECT_EQ(y.history[i].box.x, x.history[i].box.x);
      EXPECT_EQ(y.history[i].feature, x.history[i].feature);
    }
    EXPECT_EQ(y.tracked_frames, x.tracked_frames);
    EXPECT_EQ(y.score, x.score);
  }
}

TEST(TrackerSnapshot, TargetFieldsRoundTripThroughATarget) {
  const TargetSnapshot s = sample().targets[1];
  Target t(2);  // a shorter history keeps the newest observations
  restore_target(s, t);
  EXPECT_EQ(t.id, 11);
  EXPECT_EQ(t.public_id, 0);
  ASSERT_EQ(t.history.size(), 2u);
  EXPECT_EQ(t.history.back().frame, 900);
  EXPECT_EQ(t.history[0].frame, 895);
  const TargetSnapshot back = snapshot_target(t, 2);
  EXPECT_EQ(back.kalman.mean, s.kalman.mean);
  EXPECT_EQ(back.hits, 7);
  EXPECT_EQ(back.history.size(), 2u);
}

TEST(TrackerSnapshot, CorruptTruncatedOrForeignInputIsRefusedNamingTheFault) {
  const std::string good = encode_snapshot(sample());
  EXPECT_NE(error_of("").find("s.snap: not a cuetrack tracker snapshot"), std::string::npos);
  EXPECT_NE(error_of("{\"json\": true}").find("not a cuetrack tracker snapshot"), std::string::npos);
  EXPECT_NE(error_of(good.substr(0, 12)).find("s.snap: truncated"), std::string::npos);
  EXPECT_NE(error_of(good.substr(0, good.size() - 7)).find("s.snap: truncated"), std::string::npos);
  EXPECT_NE(error_of(good + "x").find("trailing bytes"), std::string::npos);
  std::string flipped = good;
  flipped[good.size() / 2] ^= 0x10;
  EXPECT_NE(error_of(flipped).find("checksum mismatch"), std::string::npos);
  std::string v3 = good;
  v3[8] = 3;
  EXPECT_NE(error_of(v3).find("snapshot version 3, this build reads version 2"), std::string::npos);
  // Well-formed but inconsistent content is refused too.
  TrackerSnapshot bad = sample();
  bad.targets[0].id = 42;  // not below next_id
  EXPECT_NE(error_of(encode_snapshot(bad)).find("target id 42 is not in 1..41"), std::string::npos);
  bad = sample();
  bad.targets[1].id = bad.targets[0].id;
  EXPECT_NE(error_of(encode_snapshot(bad)).find("occurs twice"), std::string::npos);
  bad = sample();
  bad.targets[2].kalman.mean(0) = std::nan("");
  EXPECT_NE(error_of(encode_snapshot(bad)).find("Kalman mean is not a finite number"), std::string::npos);
  bad = sample();
  bad.targets[2].public_id = bad.targets[0].public_id;
  EXPECT_NE(error_of(encode_snapshot(bad)).find("public id 4 occurs twice"), std::string::npos);
  bad = sample();
  bad.targets[0].public_id = 7;  // not below next_public_id
  EXPECT_NE(error_of(encode_snapshot(bad)).find("public id 7 is not in 0..6"), std::string::npos);
  bad = sample();
  bad.extra[1] = INFINITY;
  EXPECT_NE(error_of(encode_snapshot(bad)).find("tracker extra is not a finite number"), std::string::npos);
  bad = sample();
  bad.id_reserve = -1;
  EXPECT_NE(error_of(encode_snapshot(bad)).find("id reserve -1"), std::string::npos);
  bad = sample();
  bad.lifecycle = "sort";
  EXPECT_NE(error_of(encode_snapshot(bad)).find("unknown lifecycle 'sort'"), std::string::npos);
  bad = sample();
  bad.targets[0].history[1].frame = 901;
  EXPECT_NE(error_of(encode_snapshot(bad)).find("observation frames must increase"), std::string::npos);
}

TEST(TrackerSnapshot, FileIsWrittenAtomicallyAndReadBack) {
  const fs::path dir = fs::temp_directory_path() / ("cuetrack_snapshot_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string path = (dir / "cam.snapshot").string();
  EXPECT_THROW(read_snapshot_file(path), InputError);
  write_snapshot_file(path, sample());
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  EXPECT_EQ(read_snapshot_file(path).targets.size(), 3u);
  TrackerSnapshot next = sample();
  next.next_id = 50;
  write_snapshot_file(path, next);  // replaces the old one whole
  EXPECT_EQ(read_snapshot_file(path).next_id, 50);
  const std::string m = message_of([&] { write_snapshot_file((dir / "absent" / "x.snapshot").string(), next); });
  EXPECT_NE(m.find("absent/x.snapshot.tmp: cannot create"), std::string::npos) << m;
  fs::remove_all(dir);
}

// The fuzzer's committed seeds (tests/fuzz/make_snapshot_seeds.py writes the
// layout independently of this reader): the valid ones decode, the faulty
// ones are refused with the fault named.
TEST(TrackerSnapshot, CommittedSeedsDecodeOrFailAsTheirNamesSay) {
  const fs::path dir = fs::path(CUETRACK_SOURCE_DIR) / "tests/fuzz/corpus/snapshot_fuzz";
  if (!fs::exists(dir)) GTEST_SKIP() << "no seed corpus at " << dir;
  auto bytes = [&](const char* name) {
    std::ifstream in(dir / name, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  const TrackerSnapshot two = decode_snapshot(bytes("two_targets.snapshot"), "two");
  EXPECT_EQ(two.next_id, 9);
  ASSERT_EQ(two.targets.size(), 2u);
  EXPECT_EQ(two.targets[0].id, 3);
  EXPECT_EQ(two.targets[0].history.size(), 3u);
  EXPECT_EQ(two.targets[0].feature, (std::vector<float>{0.5f, -0.5f}));
  EXPECT_EQ(encode_snapshot(two), bytes("two_targets.snapshot"));
  EXPECT_EQ(decode_snapshot(bytes("baseline_empty.snapshot"), "e").lifecycle, "baseline");
  EXPECT_NE(error_of(bytes("truncated.snapshot")).find("truncated"), std::string::npos);
  EXPECT_NE(error_of(bytes("bit_flipped.snapshot")).find("checksum mismatch"), std::string::npos);
  EXPECT_NE(error_of(bytes("version_3.snapshot")).find("snapshot version 3"), std::string::npos);
  EXPECT_NE(error_of(bytes("version_1.snapshot")).find("snapshot version 1, this build reads version 2"),
            std::string::npos);
  EXPECT_NE(error_of(bytes("public_id_twice.snapshot")).find("public id 1 occurs twice"), std::string::npos);
  const TrackerSnapshot fin = decode_snapshot(bytes("final.snapshot"), "f");
  EXPECT_TRUE(fin.final);
  EXPECT_EQ(fin.next_public_id, 2);
  EXPECT_EQ(fin.targets.at(0).public_id, 1);
  EXPECT_EQ(two.targets[0].extra.size(), 8u);
  EXPECT_EQ(two.extra.size(), 6u);
  // What decodes restores into both trackers, or is refused naming the fault (as the fuzzer checks).
  for (const auto& entry : fs::directory_iterator(dir)) {
    TrackerSnapshot s;
    if (message_of([&] { s = decode_snapshot(bytes(entry.path().filename().string().c_str()), "seed"); }) !=
        kNoInputError) {
      continue;
    }
    for (const char* lifecycle : {"baseline", "mdp"}) {
      TrackerConfig c;
      c.lifecycle = lifecycle;
      auto t = make_tracker(c);
      const std::string m = message_of([&] { t->restore(s); });
      if (m == kNoInputError) {
        EXPECT_EQ(t->snapshot().targets.size(), s.targets.size()) << entry.path();
      } else {
        EXPECT_TRUE(t->snapshot().targets.empty()) << entry.path() << ": " << m;
      }
    }
  }
  EXPECT_NE(error_of(bytes("id_above_next.snapshot")).find("target id 9 is not in 1..8"), std::string::npos);
  EXPECT_NE(error_of(bytes("foreign.json")).find("not a cuetrack tracker snapshot"), std::string::npos);
  EXPECT_NE(error_of(bytes("header_only.snapshot")).find("truncated"), std::string::npos);
}

// Tracker::snapshot / restore: a run split at frame N, the second half in a
// new tracker restored from the first one's snapshot (through the file
// format), reports exactly what the uninterrupted run reports: ids, states,
// boxes, scores and track ends. TUD-Stadtmitte (a training sequence), on
// its detections alone.
namespace {

struct Row {
  int frame, id, state;
  double x, y, w, h, score;
  bool operator==(const Row&) const = default;
};

struct Replay {
  std::vector<Row> rows;
  std::vector<TrackEnd> ended;
  std::set<int> ids_at_split;  // public ids the first half's last frame reports
};

const std::string kSeq = std::string(CUETRACK_SHARED_DIR) + "/data/mot/TUD-Stadtmitte";

Replay replay_split(const TrackerConfig& cfg, int split, bool through_bytes = true) {
  const std::vector<MotRow> det = read_mot_file(kSeq + "/det/det.txt");
  int length = 0;
  for (const MotRow& r : det) length = std::max(length, r.frame);
  std::vector<std::vector<Detection>> by_frame(std::size_t(length) + 1);
  for (const MotRow& r : det) by_frame[std::size_t(r.frame)].push_back(Detection{r.box, r.conf, {}});
  Replay out;
  auto tracker = make_tracker(cfg);
  FramePacket p;
  p.source = "tud";
  p.width = 640, p.height = 480;
  for (int f = 1; f <= length; ++f) {
    if (f == split + 1) {
      TrackerSnapshot s = tracker->snapshot();
      s.source = "tud";
      if (through_bytes) s = decode_snapshot(encode_snapshot(s), "tud.snapshot");
      tracker = make_tracker(cfg);
      tracker->restore(s);
    }
    p.frame = f;
    p.detections = by_frame[std::size_t(f)];
    tracker->update(p);
    for (const TrackOutput& t : p.tracks) {
      out.rows.push_back({f, t.id, int(t.state), t.box.x, t.box.y, t.box.w, t.box.h, t.score});
      if (f == split && t.id > 0) out.ids_at_split.insert(t.id);
    }
    out.ended.insert(out.ended.end(), p.ended.begin(), p.ended.end());
  }
  p.ended.clear();
  tracker->finish(p);
  out.ended.insert(out.ended.end(), p.ended.begin(), p.ended.end());
  return out;
}

void expect_same_run(const TrackerConfig& cfg) {
  const int split = 90;
  const Replay whole = replay_split(cfg, 0), split_run = replay_split(cfg, split);
  ASSERT_EQ(whole.rows.size(), split_run.rows.size());
  for (std::size_t i = 0; i < whole.rows.size(); ++i) ASSERT_EQ(whole.rows[i], split_run.rows[i]) << "row " << i << ", frame " << whole.rows[i].frame;
  ASSERT_EQ(whole.ended.size(), split_run.ended.size());
  for (std::size_t i = 0; i < whole.ended.size(); ++i) {
    EXPECT_EQ(whole.ended[i].id, split_run.ended[i].id);
    EXPECT_EQ(whole.ended[i].last_frame, split_run.ended[i].last_frame);
    EXPECT_EQ(whole.ended[i].length, split_run.ended[i].length);
    EXPECT_EQ(whole.ended[i].first_frame, split_run.ended[i].first_frame);
  }
  // Not vacuous: people alive at the split are reported after it under their ids.
  std::set<int> after;
  for (const Row& r : split_run.rows)
    if (r.frame == split + 1 && r.id > 0) after.insert(r.id);
  int kept = 0;
  for (int id : split_run.ids_at_split) kept += after.count(id) ? 1 : 0;
  EXPECT_GE(kept, 3) << "people tracked across the split";
}

TrackerConfig mdp_cfg() {
  TrackerConfig c;
  c.lifecycle = "mdp";
  c.learned.fps = 25;
  c.mdp.active_policy = std::string(CUETRACK_SOURCE_DIR) + "/models/active/acf.json";
  return c;
}

}  // namespace

TEST(TrackerRestore, BaselineSplitRunGivesTheUninterruptedIds) { expect_same_run(TrackerConfig{}); }

TEST(TrackerRestore, MdpWithItsActivePolicySplitRunGivesTheUninterruptedIds) { expect_same_run(mdp_cfg()); }

TEST(TrackerRestore, MdpWithTheLearnedSimilaritySplitRunGivesTheUninterruptedIds) {
  TrackerConfig c = mdp_cfg();
  c.similarity = "learned";
  c.learned.model_dir = std::string(CUETRACK_SOURCE_DIR) + "/models";
  c.learned.model_no_appearance = c.learned.model_dir + "/target_MI.ctw";
  if (!fs::exists(c.learned.model_no_appearance)) GTEST_SKIP() << "no " << c.learned.model_no_appearance;
  expect_same_run(c);
}

// A snapshot restores ids alone when its targets are dropped (too old, or
// of another configuration): the counters never go back; after a periodic
// (not final) snapshot the restore skips the reserve, so an id given
// between that snapshot and a crash is not given again.
TEST(TrackerRestore, IdsOnlyRestoreRaisesTheCountersAndSkipsTheReserve) {
  for (const char* lifecycle : {"baseline", "mdp"}) {
    TrackerConfig c;
    c.lifecycle = lifecycle;
    c.baseline.min_hits = 1;
    c.mdp.active_frames = 1;
    TrackerSnapshot s;
    s.lifecycle = "baseline";  // ids restore across lifecycles
    s.next_id = 50;
    s.next_public_id = 20;
    s.id_reserve = 5;
    s.final = true;
    for (bool final : {true, false}) {
      s.final = final;
      auto t = make_tracker(c);
      t->restore(s);
      FramePacket p;
      p.frame = 1;
      p.width = 640, p.height = 480;
      p.detections = {Detection{Box{100, 100, 40, 100}, 0.9, {}}};
      t->update(p);
      ASSERT_EQ(p.tracks.size(), 1u) << lifecycle;
      EXPECT_EQ(p.tracks[0].id, final ? 20 : 25) << lifecycle;
      EXPECT_EQ(t->snapshot().next_id, 51) << lifecycle;
    }
  }
}

TEST(TrackerRestore, BadSnapshotsAreRefusedNamingTheFault) {
  TrackerConfig mdp = mdp_cfg();
  auto ran = make_tracker(mdp);
  FramePacket p;
  p.source = "cam";
  p.frame = 1;
  p.detections = {Detection{Box{100, 100, 40, 100}, 0.9, {}}};
  ran->update(p);
  TrackerSnapshot s = ran->snapshot();
  s.source = "cam";
  ASSERT_EQ(s.targets.size(), 1u);
  auto error = [](Tracker& t, const TrackerSnapshot& s) { return message_of([&] { t.restore(s); }); };
  EXPECT_NE(error(*ran, s).find("cam: restore() after the tracker has run"), std::string::npos);
  TrackerConfig base;
  EXPECT_NE(error(*make_tracker(base), s).find("cam: a snapshot of the mdp lifecycle cannot restore targets into the baseline"),
            std::string::npos);
  TrackerSnapshot bad = s;
  bad.targets[0].extra.resize(3);
  EXPECT_NE(error(*make_tracker(mdp), bad).find("cam: snapshot target 1: its MDP state is missing"), std::string::npos);
  bad = s;
  bad.targets[0].state = int(MdpState::Inactive);
  EXPECT_NE(error(*make_tracker(mdp), bad).find("state is not Active, Tracked or Lost"), std::string::npos);
  bad = s;
  bad.extra.resize(2);
  EXPECT_NE(error(*make_tracker(mdp), bad).find("restored Active policy state: truncated"), std::string::npos);
  // The learned similarity's state, cut or garbled: refused, and the tracker is left fresh.
  TrackerConfig learned = mdp;
  learned.similarity = "learned";
  learned.learned.model_dir = std::string(CUETRACK_SOURCE_DIR) + "/models";
  learned.learned.model_no_appearance = learned.learned.model_dir + "/target_MI.ctw";
  if (fs::exists(learned.learned.model_no_appearance)) {
    auto lt = make_tracker(learned);
    lt->update(p);
    TrackerSnapshot ls = lt->snapshot();
    ls.source = "cam";
    ASSERT_GT(ls.targets.at(0).extra.size(), 8u + 1);
    bad = ls;
    bad.targets[0].extra.pop_back();
    auto fresh = make_tracker(learned);
    EXPECT_NE(error(*fresh, bad).find("learned similarity: restored state of target 1: truncated"), std::string::npos);
    EXPECT_TRUE(fresh->snapshot().targets.empty());
    EXPECT_EQ(fresh->snapshot().frames_seen, 0);
    bad = ls;
    bad.targets[0].extra[9] = 1e300;  // the first observation's frame
    EXPECT_NE(error(*make_tracker(learned), bad).find("bad observation frame"), std::string::npos);
    EXPECT_EQ(error(*make_tracker(learned), ls), kNoInputError);
  }
  TrackerSnapshot b = s;
  b.lifecycle = "baseline";
  b.targets[0].state = 7;
  EXPECT_NE(error(*make_tracker(base), b).find("state 7 is not a baseline status"), std::string::npos);
}
