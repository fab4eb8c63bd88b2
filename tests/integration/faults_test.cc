// Faults against the real binaries; docs/faults.md lists
// every fault, its expected behaviour and the test that proves it (these
// and the ones in tests/pipeline/capture, tests/pipeline/output,
// tests/net and daemon_test.cc).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/mot_format.h"
#include "net/messages.h"
#include "pipeline/association/tracker_snapshot.h"
#include "tests/integration/process.h"
#include "tests/support/mot_sequence.h"

namespace fs = std::filesystem;
using testing_util::LineClient;
using testing_util::port_from_log;
using testing_util::Process;

namespace {

const std::string kBin = CUETRACK_BIN_DIR;

fs::path scratch(const std::string& name) { return testing_util::scratch_dir("faults", name); }

// cuetrackd on `cfg`, holding its feeds until one stream client connects;
// its stdout and stderr go to `dir`/o and `dir`/e.
Process start_daemon(const fs::path& dir, const std::string& cfg) {
  return Process({kBin + "/cuetrackd", "--config", cfg, "--wait-for-clients", "1"}, (dir / "o").string(),
                 (dir / "e").string());
}

// A client of the daemon's stream port once its log names the port (not
// connected if it never does within 30 s).
LineClient stream_client(Process& d) { return LineClient(port_from_log(d, 30)); }

std::vector<cuetrack::MotRow> rows_of(const std::string& path) { return cuetrack::read_mot_file(path); }

}  // namespace

// An image feed whose folder is moved away while it runs fails with the
// missing file named (not "cannot decode"), is reported to stream clients,
// and the other feeds go on; moved back, a SIGHUP brings it back.
TEST(Faults, ImageFeedMovedAwayFailsNamingTheFileAndSighupBringsItBack) {
  const fs::path dir = scratch("moved");
  testing_util::write_mot_sequence(dir / "cam", 200, 20, true);     // 10 s at 20 fps: moved away long before its end
  testing_util::write_mot_sequence(dir / "keep", 3000, 30, false);  // runs for the whole test
  const std::string cfg = (dir / "c.yaml").string();
  std::ofstream(cfg) << "server: {port: 0}\nhttp: {port: 0}\nfeeds:\n"
                     << "  - source: {name: cam, uri: " << (dir / "cam").string() << ", realtime: true}\n"
                     << "  - source: {name: keep, uri: " << (dir / "keep").string() << ", realtime: true}\n";
  Process d = start_daemon(dir, cfg);
  LineClient c = stream_client(d);
  ASSERT_TRUE(c.connected()) << "no stream port in the log\n" << d.err();
  std::map<std::string, int> frames;
  std::map<std::string, std::string> state;
  auto read_until = [&](auto done, double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!done() && std::chrono::steady_clock::now() < deadline) {
      auto line = c.next(5);
      if (!line) return false;
      EXPECT_FALSE(cuetrack::validate_message(*line).has_value()) << *line;
      auto j = nlohmann::json::parse(*line);
      if (j["type"] == "frame") ++frames[j["source"]];
      if (j["type"] == "source_state") state[j["source"]] = j["state"];
    }
    return done();
  };
  ASSERT_TRUE(read_until([&] { return frames["cam"] >= 10; }, 20)) << d.err();
  fs::rename(dir / "cam" / "img1", dir / "cam" / "img1.away");
  ASSERT_TRUE(read_until([&] { return state["cam"] == "failed"; }, 20)) << d.err();
  const int cam_frames = frames["cam"];
  EXPECT_LT(cam_frames, 200);
  EXPECT_NE(d.err().find("feed 'cam' failed: " + (dir / "cam" / "img1").string()), std::string::npos) << d.err();
  EXPECT_NE(d.err().find(".jpg: missing"), std::string::npos) << d.err();
  // The other feed goes on.
  const int keep_before = frames["keep"];
  ASSERT_TRUE(read_until([&] { return frames["keep"] >= keep_before + 15; }, 20)) << d.err();
  EXPECT_EQ(frames["cam"], cam_frames);

  // Back in place; a reload re-opens the failed feed (its configuration is
  // unchanged, but it failed) and leaves the running one alone.
  fs::rename(dir / "cam" / "img1.away", dir / "cam" / "img1");
  d.signal(SIGHUP);
  ASSERT_TRUE(read_until([&] { return frames["cam"] >= cam_frames + 10; }, 30)) << d.err();
  EXPECT_EQ(state["cam"], "streaming");
  EXPECT_NE(d.err().find("reloaded: kept keep; restarted cam;"), std::string::npos) << d.err();
  d.signal(SIGTERM);
  auto rc = d.wait(30);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0) << d.err();
}

// A video file moved away (renamed, even deleted) while it is read: the
// open file is read to its end, nothing is lost.
TEST(Faults, VideoFileMovedAwayMidStreamIsReadToItsEnd) {
  if (!fs::exists(CUETRACK_VTEST)) GTEST_SKIP() << "default feed not found: " << CUETRACK_VTEST;
  const fs::path dir = scratch("video_moved");
  const fs::path video = dir / "feed.avi";
  fs::copy_file(CUETRACK_VTEST, video);
  const std::string cfg = (dir / "c.yaml").string(), sum = (dir / "sum.json").string(),
                    res = (dir / "res.txt").string();
  std::ofstream(cfg) << "source: {max_frames: 40, realtime: true}\ndetector: {kind: builtin}\n";
  Process t({kBin + "/cuetrack", "track", video.string(), "--config", cfg, "--summary-json", sum, "--out", res,
             "--quiet"},
            (dir / "o").string(), (dir / "e").string());
  // Moved once the run is under way (results flow; 40 frames at 10 fps take 4 s).
  ASSERT_TRUE(testing_util::eventually([&] { return !testing_util::read_file(res).empty(); }, 60)) << t.err();
  fs::rename(video, dir / "moved.avi");
  fs::remove(dir / "moved.avi");
  auto rc = t.wait(60);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0) << t.err();
  auto j = nlohmann::json::parse(testing_util::read_file(sum));
  EXPECT_EQ(j["frames"], 40);
}

// A video file cut off mid-stream (an interrupted copy): the frames before
// the cut are processed, then the feed ends normally.
TEST(Faults, TruncatedVideoEndsAtTheCut) {
  if (!fs::exists(CUETRACK_VTEST)) GTEST_SKIP() << "default feed not found: " << CUETRACK_VTEST;
  const fs::path dir = scratch("video_cut");
  const fs::path video = dir / "cut.avi";
  {
    std::ifstream in(CUETRACK_VTEST, std::ios::binary);
    std::string head(1200000, '\0');  // 15% of the file's 8.1 MB
    in.read(head.data(), std::streamsize(head.size()));
    std::ofstream(video, std::ios::binary) << head;
  }
  const std::string sum = (dir / "sum.json").string(), res = (dir / "res.txt").string();
  std::string out, err;
  ASSERT_EQ(testing_util::run({kBin + "/cuetrack", "track", video.string(), "--out", res, "--summary-json", sum,
                               "--quiet"},
                              &out, &err),
            0)
      << err;
  const int frames = nlohmann::json::parse(testing_util::read_file(sum))["frames"];
  EXPECT_GT(frames, 50);
  EXPECT_LT(frames, 795);
  EXPECT_NO_THROW(rows_of(res));
}

// A det.txt whose last line is cut mid-field is refused at start, naming
// the file and the line; nothing runs.
TEST(Faults, TruncatedDetFileIsRefusedNamingFileAndLine) {
  if (!fs::exists(CUETRACK_VTEST)) GTEST_SKIP() << "default feed not found: " << CUETRACK_VTEST;
  const fs::path dir = scratch("truncated_det");
  const std::string det = (dir / "det.txt").string();
  std::string whole;
  for (int f = 1; f <= 30; ++f) whole += std::to_string(f) + ",-1,100,100,40,110,0.9,-1,-1,-1\n";
  std::ofstream(det) << whole.substr(0, whole.size() - 16);  // "30,-1,100,100,40,1": cut in the height
  std::string out, err;
  EXPECT_EQ(testing_util::run({kBin + "/cuetrack", "track", CUETRACK_VTEST, "--det", det, "--quiet"}, &out, &err), 1);
  EXPECT_NE(err.find(det + ":30: 6 columns, no score, where line 1 has one"), std::string::npos) << err;
  // The daemon refuses it the same way.
  const std::string cfg = (dir / "c.yaml").string();
  std::ofstream(cfg) << "source: {uri: " << CUETRACK_VTEST << "}\ndetector: {kind: file, det_file: " << det
                     << "}\nserver: {port: 0}\nhttp: {port: 0}\n";
  EXPECT_EQ(testing_util::run({kBin + "/cuetrackd", "--config", cfg}, &out, &err, 60), 1);
  EXPECT_NE(err.find(det + ":30:"), std::string::npos) << err;
}

// The disk holding the results file is full: the run fails with the file
// and the reason named, it does not go on silently losing results.
TEST(Faults, FullDiskForTheResultsFileFailsNamingTheFile) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "/dev/full not available";
  const fs::path dir = scratch("full");
  testing_util::write_mot_sequence(dir / "seq", 100, 30, false);
  std::string out, err;
  EXPECT_EQ(testing_util::run({kBin + "/cuetrack", "track", (dir / "seq").string(), "--out", "/dev/full", "--quiet"},
                              &out, &err),
            3)
      << "3: a runtime failure (1 is bad input)\n" << err;
  EXPECT_NE(err.find("/dev/full"), std::string::npos) << err;
  EXPECT_NE(err.find("/dev/full: write failed"), std::string::npos) << err;
  // In the daemon the feed fails, stream clients are told, the exit code is 1.
  const std::string cfg = (dir / "c.yaml").string();
  std::ofstream(cfg) << "source: {name: seq, uri: " << (dir / "seq").string()
                     << "}\noutput: {mot_file: /dev/full}\nserver: {port: 0}\nhttp: {port: 0}\n";
  Process d = start_daemon(dir, cfg);
  LineClient c = stream_client(d);
  ASSERT_TRUE(c.connected()) << "no stream port in the log\n" << d.err();
  std::string last_state;
  while (auto line = c.next(30)) {
    auto j = nlohmann::json::parse(*line);
    if (j["type"] == "source_state") last_state = j["state"];
  }
  EXPECT_EQ(last_state, "failed");
  auto rc = d.wait(30);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 1) << d.err();
  EXPECT_NE(d.err().find("feed 'seq' failed: /dev/full"), std::string::npos) << d.err();
}

// SIGTERM mid-stream: the results file holds every frame up to the last
// one processed, each complete, exactly as an uninterrupted run has them.
TEST(Faults, SigtermMidStreamLeavesResultsCompleteUpToTheLastFrame) {
  const fs::path dir = scratch("sigterm");
  testing_util::write_mot_sequence(dir / "seq", 600, 30, false);  // 20 s at 30 fps
  const std::string cfg = (dir / "c.yaml").string(), res = (dir / "daemon.txt").string();
  std::ofstream(cfg) << "source: {name: seq, uri: " << (dir / "seq").string()
                     << ", realtime: true}\nserver: {port: 0}\nhttp: {port: 0}\ntracker: {baseline: {min_hits: 1}}\n"
                     << "output: {mot_file: " << res << "}\n";
  Process d = start_daemon(dir, cfg);
  LineClient c = stream_client(d);
  ASSERT_TRUE(c.connected()) << "no stream port in the log\n" << d.err();
  int last_frame = 0;
  const auto t0 = std::chrono::steady_clock::now();
  bool signalled = false;
  while (auto line = c.next(30)) {
    auto j = nlohmann::json::parse(*line);
    if (j["type"] == "frame") last_frame = j["frame"];
    if (!signalled && std::chrono::steady_clock::now() - t0 > std::chrono::milliseconds(2000)) {
      d.signal(SIGTERM);
      signalled = true;
    }
  }
  auto rc = d.wait(30);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0) << d.err();
  ASSERT_GT(last_frame, 10);
  ASSERT_LT(last_frame, 600) << "SIGTERM came after the end";

  // The uninterrupted run of the same frames (same tracker, not paced).
  const std::string full = (dir / "full.txt").string(), cli_cfg = (dir / "cli.yaml").string();
  std::ofstream(cli_cfg) << "tracker: {baseline: {min_hits: 1}}\n";
  std::string out, err;
  ASSERT_EQ(testing_util::run({kBin + "/cuetrack", "track", (dir / "seq").string(), "--config", cli_cfg, "--out", full,
                               "--quiet"},
                              &out, &err),
            0)
      << err;
  auto a = rows_of(res), b = rows_of(full);
  std::erase_if(b, [&](const cuetrack::MotRow& r) { return r.frame > last_frame; });
  ASSERT_EQ(a.size(), b.size()) << "daemon's file vs an uninterrupted run, frames 1.." << last_frame;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].frame, b[i].frame) << "row " << i;
    ASSERT_EQ(a[i].id, b[i].id) << "row " << i;
    EXPECT_NEAR(a[i].box.x, b[i].box.x, 1e-6);
    EXPECT_NEAR(a[i].box.h, b[i].box.h, 1e-6);
  }
  // The file ends with a complete line.
  const std::string text = testing_util::read_file(res);
  EXPECT_EQ(text.back(), '\n');
}

// A file fed with loop: true (and realtime: true, as a replayed camera)
// wraps into a new segment: the stream's frame numbers start over with a
// higher `segment`, every target of the pass ends at the wrap, ids keep
// growing; the daemon runs on (here until max_frames, three passes and a
// half) and exits normally.
TEST(Faults, LoopingFileReplaysIndefinitelyWithNewIdsEachPass) {
  const fs::path dir = scratch("loop");
  testing_util::write_mot_sequence(dir / "LOOP-01", 20, 25, false);
  const std::string cfg = (dir / "c.yaml").string();
  std::ofstream(cfg) << "source: {name: replay, uri: " << (dir / "LOOP-01").string()
                     << ", loop: true, realtime: true, max_frames: 70}\nserver: {port: 0}\nhttp: {enabled: false}\n";
  Process d = start_daemon(dir, cfg);
  LineClient c = stream_client(d);
  ASSERT_TRUE(c.connected()) << d.err();
  std::map<int, std::set<int>> ids;  // segment -> ids reported tracked
  std::map<int, int> frames;         // segment -> frames
  std::map<int, std::vector<int>> ended_at_wrap;  // segment -> ids ended right after its first frame
  int segment = -1, last_frame = 0, end_frames = -1;
  while (auto line = c.next(30)) {
    ASSERT_FALSE(cuetrack::validate_message(*line).has_value()) << *line;
    const auto j = nlohmann::json::parse(*line);
    if (j["type"] == "frame") {
      const int s = j["segment"], f = j["frame"];
      if (s != segment) {
        ASSERT_EQ(s, segment + 1) << *line;
        ASSERT_EQ(f, 1) << *line;
        segment = s;
      } else {
        ASSERT_GT(f, last_frame) << *line;
      }
      last_frame = f;
      ++frames[s];
      for (const auto& t : j["tracks"])
        if (t["state"] == "tracked") ids[s].insert(t["id"].get<int>());
    } else if (j["type"] == "track_end" && j["frame"] == 1 && segment > 0) {
      ended_at_wrap[segment].push_back(j["id"]);
      EXPECT_EQ(j["last_frame"], 20) << *line;
    } else if (j["type"] == "end") {
      end_frames = j["frames"];
    }
  }
  const auto rc = d.wait(30);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0) << d.err();
  EXPECT_EQ(end_frames, 70);
  ASSERT_EQ(segment, 3) << d.err();
  EXPECT_EQ(frames[0], 20);
  EXPECT_EQ(frames[1], 20);
  EXPECT_EQ(frames[2], 20);
  EXPECT_EQ(frames[3], 10);
  for (int s = 1; s <= 3; ++s) {
    ASSERT_EQ(ids[s].size(), 2u) << "segment " << s;
    EXPECT_GT(*ids[s].begin(), *ids[s - 1].rbegin()) << "ids keep growing across the wrap";
    std::vector<int> prev(ids[s - 1].begin(), ids[s - 1].end());
    std::sort(ended_at_wrap[s].begin(), ended_at_wrap[s].end());
    EXPECT_EQ(ended_at_wrap[s], prev) << "the people of pass " << s - 1 << " end at the wrap";
  }
  EXPECT_EQ(d.err().find("increasing frame numbers"), std::string::npos) << d.err();
}

// Identities across restarts (daemon/tracker_state.h). The live-paced feed:
// the simulated V4L2 camera (kind v4l2, paced at 30 fps, so the daemon runs
// it as a live feed), its scene given by a det file of two people walking
// slowly right, so a restart that goes on after the snapshot's last frame
// sees them where they were.
namespace {

void write_walk_det(const fs::path& file, int frames) {
  std::ofstream det(file);
  for (int f = 1; f <= frames; ++f)
    for (int k = 0; k < 2; ++k) det << f << ",-1," << 10 + f * 0.1 + k * 150 << "," << 60 + k * 40 << ",30,80,0.9,-1,-1,-1\n";
}

// `feeds` lines (each "  - source: {name: NAME, ...}") share the camera, the det file and the state section.
std::string live_config(const fs::path& dir, const std::string& state, const std::vector<std::string>& names = {"cam"}) {
  std::ostringstream c;
  c << "detector: {kind: file, det_file: " << (dir / "det.txt").string() << "}\nserver: {port: 0}\nhttp: {enabled: false}\n"
    << "state: {dir: " << (dir / "state").string() << ", " << state << "}\nfeeds:\n";
  for (const auto& n : names) c << "  - source: {name: " << n << ", uri: 'sim:bars', kind: v4l2, width: 320, height: 240}\n";
  return c.str();
}

struct Seen {
  int frames = 0, first_frame = 0, last_frame = 0, max_id = 0;
  std::set<int> last_ids;  // ids tracked in the last frame
  std::set<int> ids;       // every id tracked
};

// Frame messages of `source` until `enough` says so or the stream ends.
Seen read_frames(LineClient& c, const std::string& source, const std::function<bool(const Seen&)>& enough) {
  Seen s;
  while (!enough(s)) {
    auto line = c.next(20);
    if (!line) break;
    const auto j = nlohmann::json::parse(*line);
    if (j["type"] != "frame" || j["source"] != source) continue;
    const int f = j["frame"];
    if (s.frames++ == 0) s.first_frame = f;
    s.last_frame = f;
    s.last_ids.clear();
    for (const auto& t : j["tracks"])
      if (t["state"] == "tracked") {
        const int id = t["id"];
        s.last_ids.insert(id);
        s.ids.insert(id);
        s.max_id = std::max(s.max_id, id);
      }
  }
  return s;
}

// "frames go on after N" in a restore line of `log`, or -1.
int restored_after(const std::string& log) {
  std::smatch m;
  const std::regex re("restored 2 target\\(s\\) from [^ ]+ \\([0-9.]+ s old[^)]*\\); frames go on after ([0-9]+)");
  return std::regex_search(log, m, re) ? std::stoi(m[1]) : -1;
}

}  // namespace

// kill -9 mid-stream: the restart restores the last periodic snapshot (at
// most interval_s old): the two people keep their ids, the frame numbers go
// on after the snapshot's last frame, and no id is given again.
TEST(Faults, KillNineRestartRestoresTheLastSnapshotAndIdsContinue) {
  const fs::path dir = scratch("kill9");
  write_walk_det(dir / "det.txt", 3000);
  const std::string cfg = (dir / "c.yaml").string();
  std::ofstream(cfg) << live_config(dir, "interval_s: 0.3, max_age_s: 10");
  fs::create_directories(dir / "1");
  fs::create_directories(dir / "2");
  Seen before;
  {
    Process d = start_daemon(dir / "1", cfg);
    LineClient c = stream_client(d);
    ASSERT_TRUE(c.connected()) << d.err();
    before = read_frames(c, "cam", [](const Seen& s) { return s.frames >= 45 && s.last_ids.size() == 2; });
    ASSERT_EQ(before.last_ids.size(), 2u) << d.err();
    std::this_thread::sleep_for(std::chrono::milliseconds(700));  // a snapshot or two with both people
    d.signal(SIGKILL);
    EXPECT_EQ(d.wait(10), -SIGKILL);
  }
  ASSERT_TRUE(fs::exists(dir / "state" / "cam.snapshot"));
  Process d = start_daemon(dir / "2", cfg);
  LineClient c = stream_client(d);
  ASSERT_TRUE(c.connected()) << d.err();
  const Seen after = read_frames(c, "cam", [](const Seen& s) { return s.frames >= 15; });
  const std::string log = d.err();
  const int n = restored_after(log);
  ASSERT_GT(n, 0) << log;
  EXPECT_GT(after.first_frame, n) << "frame numbers go on after the snapshot's";
  EXPECT_EQ(after.ids, before.last_ids) << "the same two people under the same ids\n" << log;
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait(20), 0) << d.err();
}

// SIGTERM drains and writes a final snapshot after the last frame: the
// restart goes on exactly after it with the same ids. A snapshot older than
// state.max_age_s restores no target, but the ids go on above the old ones.
TEST(Faults, SigtermSnapshotRestoresOnRestartAndATooOldOneKeepsOnlyTheIds) {
  const fs::path dir = scratch("sigterm_restore");
  write_walk_det(dir / "det.txt", 3000);
  const std::string cfg = (dir / "c.yaml").string();
  std::ofstream(cfg) << live_config(dir, "interval_s: 2, max_age_s: 10");
  for (const char* k : {"1", "2", "3"}) fs::create_directories(dir / k);
  auto run = [&](const char* k, const std::function<bool(const Seen&)>& enough, std::string* log) {
    Process d = start_daemon(dir / k, cfg);
    LineClient c = stream_client(d);
    EXPECT_TRUE(c.connected()) << d.err();
    Seen s = read_frames(c, "cam", enough);
    d.signal(SIGTERM);
    const Seen rest = read_frames(c, "cam", [](const Seen&) { return false; });  // the drain, to the end
    if (rest.frames > 0) s.last_frame = rest.last_frame, s.last_ids = rest.last_ids;
    EXPECT_EQ(d.wait(20), 0) << d.err();
    *log = d.err();
    return s;
  };
  std::string log1, log2, log3;
  const Seen a = run("1", [](const Seen& s) { return s.frames >= 30 && s.last_ids.size() == 2; }, &log1);
  ASSERT_EQ(a.last_ids.size(), 2u) << log1;
  const Seen b = run("2", [](const Seen& s) { return s.frames >= 15; }, &log2);
  EXPECT_EQ(restored_after(log2), a.last_frame) << log2;
  // The first frame after the final snapshot's (a live feed may drop a frame or two on a busy machine).
  EXPECT_GT(b.first_frame, a.last_frame);
  EXPECT_LE(b.first_frame, a.last_frame + 30);
  EXPECT_EQ(b.ids, a.last_ids) << log2;

  std::ofstream(cfg, std::ios::trunc) << live_config(dir, "interval_s: 2, max_age_s: 0.2");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const Seen c = run("3", [](const Seen& s) { return s.frames >= 15 && s.last_ids.size() == 2; }, &log3);
  EXPECT_NE(log3.find("cam.snapshot too old"), std::string::npos) << log3;
  EXPECT_NE(log3.find("its targets start fresh, new ids from " + std::to_string(b.max_id + 1)), std::string::npos)
      << log3;
  EXPECT_LT(c.first_frame, 30) << "no offset: the frame numbers start over";
  ASSERT_FALSE(c.ids.empty());
  EXPECT_GT(*c.ids.begin(), b.max_id) << "ids never go back";
}

// A corrupt, truncated, foreign or other version's snapshot: a warning
// naming the file and the fault, the file kept as .refused, the feed starts
// fresh (ids from 1) and the daemon runs on. A feed whose snapshots cannot
// be written says so once and tracks on.
TEST(Faults, CorruptTruncatedOrForeignSnapshotIsRefusedAndTheFeedStartsFresh) {
  const fs::path dir = scratch("bad_snapshot");
  write_walk_det(dir / "det.txt", 3000);
  fs::create_directories(dir / "state");
  const std::string good = [] {
    cuetrack::TrackerSnapshot s;
    s.source = "elsewhere";
    s.lifecycle = "mdp";
    s.next_id = s.next_public_id = 5;
    return cuetrack::encode_snapshot(s);
  }();
  std::string flipped = good;
  flipped[flipped.size() - 3] ^= 0x40;
  std::string v1 = good;
  v1[8] = 1;
  const std::map<std::string, std::pair<std::string, std::string>> files = {
      {"corrupt", {flipped, "checksum mismatch (the file is corrupt)"}},
      {"truncated", {good.substr(0, good.size() / 2), "truncated"}},
      {"json", {"{\"next_id\": 5, \"targets\": []}\n", "not a cuetrack tracker snapshot"}},
      {"other", {good, "a snapshot of feed 'elsewhere', not of 'other'"}},
      {"old", {v1, "snapshot version 1, this build reads version 2"}},
  };
  std::vector<std::string> names;
  for (const auto& [name, f] : files) {
    std::ofstream(dir / "state" / (name + ".snapshot"), std::ios::binary) << f.first;
    names.push_back(name);
  }
  // A feed whose snapshots cannot be written (their temporary file is taken by a directory) tracks on.
  fs::create_directories(dir / "state" / "blocked.snapshot.tmp");
  names.push_back("blocked");
  const std::string cfg = (dir / "c.yaml").string();
  std::ofstream(cfg) << live_config(dir, "interval_s: 0.5", names);
  Process d = start_daemon(dir, cfg);
  LineClient c = stream_client(d);
  ASSERT_TRUE(c.connected()) << d.err();
  std::map<std::string, std::set<int>> ids;
  for (int lines = 0; lines < 2000; ++lines) {
    auto line = c.next(20);
    ASSERT_TRUE(line) << d.err();
    const auto j = nlohmann::json::parse(*line);
    if (j["type"] != "frame") continue;
    for (const auto& t : j["tracks"])
      if (t["state"] == "tracked") ids[j["source"]].insert(t["id"].get<int>());
    bool all = true;
    for (const auto& n : names) all = all && ids[n].size() == 2;
    if (all) break;
  }
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait(20), 0) << d.err();
  const std::string log = d.err();
  const std::string blocked = "feed 'blocked': cannot write its snapshot: " + (dir / "state" / "blocked.snapshot.tmp").string() +
                              ": cannot create: Is a directory";
  EXPECT_NE(log.find(blocked), std::string::npos) << log;
  EXPECT_EQ(log.find(blocked), log.rfind(blocked)) << "one line, not one per snapshot";
  EXPECT_EQ(ids["blocked"], (std::set<int>{1, 2}));
  for (const auto& [name, f] : files) {
    const std::string path = (dir / "state" / (name + ".snapshot")).string();
    EXPECT_NE(log.find("feed '" + name + "': snapshot refused, starting fresh: " + path + ": "), std::string::npos)
        << name << "\n" << log;
    EXPECT_NE(log.find(f.second), std::string::npos) << name << ": " << f.second << "\n" << log;
    EXPECT_EQ(ids[name], (std::set<int>{1, 2})) << name << " starts fresh";
    EXPECT_EQ(testing_util::read_file(path + ".refused"), f.first) << "kept as it was";
    const std::string now = testing_util::read_file(path);
    EXPECT_EQ(now.substr(0, 8), "CTSNAP\r\n") << name << ": a valid snapshot replaces it at the drain";
    EXPECT_NE(now, f.first) << name;
  }
}

// A SIGHUP that changes a live feed's tracker settings restarts it: the old
// pipeline's drain writes its final snapshot, the new one restores it (same
// lifecycle, similarity, features and family): the people keep their ids.
TEST(Faults, ReloadThatRestartsALiveFeedRestoresItsTargets) {
  const fs::path dir = scratch("reload_restore");
  write_walk_det(dir / "det.txt", 3000);
  const std::string cfg = (dir / "c.yaml").string();
  std::ofstream(cfg) << live_config(dir, "interval_s: 2");
  Process d = start_daemon(dir, cfg);
  LineClient c = stream_client(d);
  ASSERT_TRUE(c.connected()) << d.err();
  const Seen before = read_frames(c, "cam", [](const Seen& s) { return s.frames >= 30 && s.last_ids.size() == 2; });
  ASSERT_EQ(before.last_ids.size(), 2u) << d.err();
  std::ofstream(cfg, std::ios::trunc) << live_config(dir, "interval_s: 2") << "    tracker: {max_age: 20}\n";
  d.signal(SIGHUP);
  bool reloaded = false;
  while (auto line = c.next(20)) {
    const auto j = nlohmann::json::parse(*line);
    if (j["type"] == "reload") {
      reloaded = true;
      break;
    }
  }
  ASSERT_TRUE(reloaded) << d.err();
  const Seen after = read_frames(c, "cam", [](const Seen& s) { return s.frames >= 15; });
  EXPECT_EQ(after.ids, before.last_ids) << d.err();
  EXPECT_GT(after.first_frame, before.last_frame);
  EXPECT_NE(d.err().find("feed 'cam': restored 2 target(s)"), std::string::npos) << d.err();
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait(20), 0) << d.err();
}
