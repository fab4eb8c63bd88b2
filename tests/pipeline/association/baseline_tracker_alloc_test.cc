// The hot path must not allocate once warm: operator new is counted while
// update() runs on a steady scene (same people, no births, no deaths).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "pipeline/association/tracker.h"

#include "tests/support/alloc_counter.h"

namespace cuetrack {
namespace {

TEST(TrackerHotPath, TheCounterSeesAllocations) {
  std::vector<int>* v = nullptr;
  EXPECT_GE(allocations_in([&] { v = new std::vector<int>(10); }), 2);
  delete v;
}

TEST(TrackerHotPath, DoesNotAllocateOnceWarm) {
  for (bool features : {false, true}) {
    TrackerConfig cfg;
    auto tr = make_tracker(cfg);
    // 30 people on a grid walking right; packets prebuilt so only update() runs in the window.
    const int frames = 120;
    std::vector<FramePacket> ps(static_cast<std::size_t>(frames));
    for (int f = 0; f < frames; ++f) {
      FramePacket& p = ps[std::size_t(f)];
      p.frame = f + 1;
      p.width = 1920, p.height = 1080;
      for (int k = 0; k < 30; ++k) {
        Detection d{Box{100.0 + 150 * (k % 10) + 2 * f, 100.0 + 300 * (k / 10), 40, 100}, 1.0, {}};
        if (features) d.feature = {0.6f, 0.8f, 0.0f};
        p.detections.push_back(d);
      }
    }
    // Warm: the first 60 frames fill histories and buffers. Reuse each
    // packet's output vectors the way a runner would (one packet, many frames).
    FramePacket out;
    for (int f = 0; f < 60; ++f) {
      std::swap(out.detections, ps[std::size_t(f)].detections);
      out.frame = f + 1;
      tr->update(out);
      std::swap(out.detections, ps[std::size_t(f)].detections);
    }
    ASSERT_EQ(out.tracks.size(), 30u);
    long during = 0;
    for (int f = 60; f < frames; ++f) {
      std::swap(out.detections, ps[std::size_t(f)].detections);
      out.frame = f + 1;
      during += allocations_in([&] { tr->update(out); });
      std::swap(out.detections, ps[std::size_t(f)].detections);
    }
    EXPECT_EQ(during, 0) << "allocations in 60 warm frames (features " << features << ")";
    EXPECT_EQ(out.tracks.size(), 30u);
  }
}

}  // namespace
}  // namespace cuetrack
