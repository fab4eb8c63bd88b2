#include "pipeline/association/tracker_snapshot.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"

using namespace cuetrack;
namespace fs = std::filesystem;

namespace {

TrackerSnapshot sample() {
  TrackerSnapshot s;
  s.source = "gate cam";
  s.lifecycle = "mdp";
  s.saved_unix_ms = 1765680000123;
  s.next_id = 42;
  s.last_frame = 900;
  for (int k = 0; k < 3; ++k) {
    TargetSnapshot t;
    t.id = 10 + k;
    t.state = 2;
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
  try {
    decode_snapshot(bytes, "s.snap");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(TrackerSnapshot, RoundTripKeepsEveryField) {
  const TrackerSnapshot a = sample();
  const TrackerSnapshot b = decode_snapshot(encode_snapshot(a), "s.snap");
  EXPECT_EQ(b.source, a.source);
  EXPECT_EQ(b.lifecycle, a.lifecycle);
  EXPECT_EQ(b.saved_unix_ms, a.saved_unix_ms);
  EXPECT_EQ(b.next_id, 42);
  EXPECT_EQ(b.last_frame, 900);
  ASSERT_EQ(b.targets.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    const TargetSnapshot &x = a.targets[k], &y = b.targets[k];
    EXPECT_EQ(y.id, x.id);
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
  std::string v2 = good;
  v2[8] = 2;
  EXPECT_NE(error_of(v2).find("snapshot version 2, this build reads version 1"), std::string::npos);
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
  try {
    write_snapshot_file((dir / "absent" / "x.snapshot").string(), next);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("absent/x.snapshot.tmp: cannot create"), std::string::npos) << e.what();
  }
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
  EXPECT_NE(error_of(bytes("version_2.snapshot")).find("snapshot version 2"), std::string::npos);
  EXPECT_NE(error_of(bytes("id_above_next.snapshot")).find("target id 9 is not in 1..8"), std::string::npos);
  EXPECT_NE(error_of(bytes("foreign.json")).find("not a cuetrack tracker snapshot"), std::string::npos);
  EXPECT_NE(error_of(bytes("header_only.snapshot")).find("truncated"), std::string::npos);
}
