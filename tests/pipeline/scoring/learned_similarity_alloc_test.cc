// LearnedSimilarity's hot path does not allocate once warm: operator new is
// counted while score() and the hooks run on a steady scene (same people).
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include <tbb/global_control.h>

#include "pipeline/scoring/learned_similarity.h"
#include "tests/pipeline/scoring/learned_fixture.h"

#include "tests/support/alloc_counter.h"

namespace cuetrack {
namespace {

TEST(LearnedHotPath, TheCounterSeesAllocations) {
  std::vector<int>* v = nullptr;
  EXPECT_GE(allocations_in([&] { v = new std::vector<int>(10); }), 2);
  delete v;
}

TEST(LearnedHotPath, ScoreAndHooksDoNotAllocateOnceWarm) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  for (bool prefilter : {false, true}) {
    testing::RandomModelSpec s;
    s.dA = 16;
    LearnedParams lp;
    lp.model = testing::write_random_model(s, "alloc.ctw");
    lp.prefilter = prefilter;
    lp.min_prob = 0;
    LearnedSimilarity sim(lp);
    const int n = 8;
    std::vector<std::unique_ptr<Target>> targets;
    std::vector<const Target*> view;
    CostMatrix cost;
    FramePacket p;
    p.width = 1920;
    p.height = 1080;
    p.detections.resize(n);
    long during = 0;
    for (int f = 1; f <= 30; ++f) {
      p.frame = f;
      for (int i = 0; i < n; ++i) {
        Detection& d = p.detections[std::size_t(i)];
        d.box = {100.0 + 200 * i + 3 * f, 300.0 + (f % 3), 60, 150};
        if (d.feature.empty()) d.feature.assign(16, 0.25f);
        d.feature[std::size_t(i % 16)] = 0.5f + 0.01f * float(f % 5);
      }
      if (f == 20) {
        g_allocs = 0;
        g_counting = true;
      }
      sim.begin_frame(p);
      if (!view.empty()) sim.score(view, p.detections, cost);
      for (int i = 0; i < n; ++i) {
        if (f == 1) {
          targets.push_back(std::make_unique<Target>(8));
          targets.back()->id = i + 1;
          view.push_back(targets.back().get());
          sim.on_target_created(*targets.back(), p.detections[std::size_t(i)]);
        } else {
          // target 3 is missed every third frame: its cache is kept, then rebuilt
          sim.on_target_updated(*targets[std::size_t(i)], (i == 3 && f % 3 == 0) ? nullptr : &p.detections[std::size_t(i)]);
        }
        targets[std::size_t(i)]->predicted = p.detections[std::size_t(i)].box;
      }
    }
    g_counting = false;
    during = g_allocs.load();
    EXPECT_EQ(during, 0) << "prefilter " << prefilter;
    EXPECT_FALSE(std::isnan(sim.last_probabilities()[0]));
  }
}

}  // namespace
}  // namespace cuetrack
