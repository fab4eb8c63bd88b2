// pipeline/association/tracker: the registries of lifecycles and
// similarities behind make_tracker, and validation naming the key.
#include "pipeline/association/tracker.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/error.h"
#include "pipeline/association/baseline_tracker.h"
#include "pipeline/association/mdp_tracker.h"
#include "tests/support/fake_clock.h"
#include "tests/support/input_error.h"
#include "tests/support/pipeline_harness.h"

namespace cuetrack {
namespace {

TEST(TrackerRegistry, EveryListedKindBuilds) {
  EXPECT_EQ(tracker_lifecycles(), (std::vector<std::string>{"baseline", "mdp"}));
  EXPECT_EQ(tracker_similarities(), (std::vector<std::string>{"handcrafted", "learned"}));
  for (const std::string& lifecycle : tracker_lifecycles()) {
    TrackerConfig c;
    c.lifecycle = lifecycle;
    auto t = make_tracker(c);
    ASSERT_NE(t, nullptr) << lifecycle;
    FramePacket p;
    p.frame = 1;
    p.detections = {Detection{Box{10, 10, 40, 100}, 1, {}}};
    t->update(p);  // runs
  }
  TrackerConfig c;
  EXPECT_NE(make_similarity(c), nullptr);
}

TEST(TrackerConfig, BadValuesNameTheirKey) {
  auto expect_key = [](TrackerConfig c, const std::string& key) {
    const std::string m = testing::message_of([&] { make_tracker(c); });
    EXPECT_EQ(m.rfind(key + ":", 0), 0u) << m;
  };
  TrackerConfig c;
  EXPECT_NO_THROW(make_tracker(c));
  c = {}; c.baseline.max_age = 0; expect_key(c, "tracker.baseline.max_age");
  c = {}; c.baseline.min_hits = 0; expect_key(c, "tracker.baseline.min_hits");
  c = {}; c.history_length = 0; expect_key(c, "tracker.history_length");
  c = {}; c.baseline.second_stage_min_iou = 0; expect_key(c, "tracker.baseline.second_stage_min_iou");
  c = {}; c.baseline.second_stage_min_iou = 1.5; expect_key(c, "tracker.baseline.second_stage_min_iou");
  c = {}; c.lost_score_decay = -0.1; expect_key(c, "tracker.lost_score_decay");
  c = {}; c.feature_momentum = 1.0; expect_key(c, "tracker.feature_momentum");
  c = {}; c.kalman.std_weight_position = 0; expect_key(c, "tracker.kalman.std_position");
  c = {}; c.kalman.std_weight_velocity = NAN; expect_key(c, "tracker.kalman.std_velocity");
  c = {}; c.handcrafted.iou_weight = -1; expect_key(c, "tracker.handcrafted.iou_weight");
  c = {}; c.handcrafted.iou_weight = 0; c.handcrafted.center_weight = 0; expect_key(c, "tracker.handcrafted.iou_weight");
  c = {}; c.handcrafted.appearance_weight = INFINITY; expect_key(c, "tracker.handcrafted.appearance_weight");
  c = {}; c.handcrafted.gate_min_iou = 2; expect_key(c, "tracker.handcrafted.gate_min_iou");
  c = {}; c.handcrafted.gate_max_center_dist = -1; expect_key(c, "tracker.handcrafted.gate_max_center_dist");
  c = {}; c.handcrafted.gate_center_growth = NAN; expect_key(c, "tracker.handcrafted.gate_center_growth");
  c = {}; c.handcrafted.gate_max_height_ratio = 0.5; expect_key(c, "tracker.handcrafted.gate_max_height_ratio");
  c = {}; c.handcrafted.gate_min_appearance = 1.1; expect_key(c, "tracker.handcrafted.gate_min_appearance");
  c = {}; c.similarity = "lstm"; expect_key(c, "tracker.similarity");
  c = {}; c.lifecycle = "sort"; expect_key(c, "tracker.lifecycle");
}

// A similarity whose frame set-up takes 3 ms of a fake clock.
struct SlowBeginFrame final : Similarity {
  explicit SlowBeginFrame(testing_util::FakeClock& c) : clock(c) {}
  testing_util::FakeClock& clock;
  void begin_frame(const FramePacket&) override { clock.advance(std::chrono::milliseconds(3)); }
  void score(const std::vector<const Target*>&, const std::vector<Detection>&, CostMatrix&) override {}
};

TEST(Tracker, TimesItsScoringOnThePipelinesClock) {
  for (const std::string lifecycle : {"baseline", "mdp"}) {
    SCOPED_TRACE(lifecycle);
    testing_util::FakeClock clock;
    TrackerConfig cfg;
    cfg.lifecycle = lifecycle;
    auto sim = std::make_unique<SlowBeginFrame>(clock);
    std::unique_ptr<Tracker> tracker;
    if (lifecycle == "mdp") tracker = std::make_unique<MdpTracker>(cfg, std::move(sim));
    else tracker = std::make_unique<BaselineTracker>(cfg, std::move(sim));
    testing_util::VectorSink sink;
    PipelineStages st = testing_util::harness_stages(testing_util::numbered_packets(3), std::move(tracker), sink);
    st.clock = &clock;  // the runner hands it to the tracker
    testing_util::run_pipeline(std::move(st));
    const auto packets = sink.packets();
    ASSERT_EQ(packets.size(), 3u);
    for (const FramePacket& p : packets) {
      EXPECT_DOUBLE_EQ(p.stage_ms[int(Stage::Scoring)], 3.0);  // the fake time, not the microseconds that passed
      EXPECT_DOUBLE_EQ(p.stage_ms[int(Stage::Association)], 0.0);
    }
  }
}

}  // namespace
}  // namespace cuetrack
