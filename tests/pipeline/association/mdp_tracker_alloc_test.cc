// The MDP hot path once warm: operator new is counted while update() runs on
// a steady scene (same people, no births, no deaths), without pixels, and
// with pixels where every 4th frame lacks detections (the flow runs).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <random>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "pipeline/association/mdp_tracker.h"

#include "tests/support/alloc_counter.h"

namespace cuetrack {
namespace {

// Allocations in warm frames where no flow ran, and the per-frame counts of
// the frames where it did (OpenCV's calcOpticalFlowPyrLK allocates its own
// work buffers inside each call; ours are all reused).
long warm_allocations(bool pixels, long* flow_frames, std::vector<long>* flow_allocs = nullptr) {
  TrackerConfig cfg;
  cfg.lifecycle = "mdp";
  auto tr = make_tracker(cfg);
  const int frames = 80, people = 12;
  cv::Mat tex(100, 40, CV_8UC3);
  std::mt19937 rng(1);
  for (int y = 0; y < tex.rows; ++y)
    for (int x = 0; x < tex.cols; ++x)
      tex.at<cv::Vec3b>(y, x) = cv::Vec3b((unsigned char)(rng() % 256), (unsigned char)(rng() % 256), (unsigned char)(rng() % 256));
  std::vector<FramePacket> ps(static_cast<std::size_t>(frames));
  for (int f = 0; f < frames; ++f) {
    FramePacket& p = ps[std::size_t(f)];
    p.frame = f + 1;
    p.width = 960, p.height = 540;
    if (pixels) p.image = cv::Mat(540, 960, CV_8UC3, cv::Scalar(110, 110, 110));
    for (int k = 0; k < people; ++k) {
      const Box b{60.0 + 140 * (k % 6) + 2 * f, 80.0 + 250 * (k / 6), 40, 100};
      if (pixels) tex.copyTo(p.image(cv::Rect(int(b.x), int(b.y), 40, 100)));
      // With pixels, every 4th frame after the warm-up start has no detections: the flow carries.
      if (!pixels || f < 10 || f % 4 != 0) p.detections.push_back(Detection{b, 1.0, {}});
    }
  }
  FramePacket out;
  auto feed = [&](int f) {
    std::swap(out.detections, ps[std::size_t(f)].detections);
    out.image = ps[std::size_t(f)].image;  // shares the pixels: no copy
    out.frame = f + 1;
    out.width = 960, out.height = 540;
    tr->update(out);
    std::swap(out.detections, ps[std::size_t(f)].detections);
  };
  for (int f = 0; f < 40; ++f) feed(f);
  EXPECT_EQ(out.tracks.size(), std::size_t(people));
  long during = 0;
  for (int f = 40; f < frames; ++f) {
    const long allocs = allocations_in([&] { feed(f); });
    const bool flow_frame = pixels && f % 4 == 0;
    if (flow_frame && flow_allocs) flow_allocs->push_back(allocs);
    else during += allocs;
    if (std::getenv("MDP_ALLOC_TRACE")) std::fprintf(stderr, "frame %d: %ld\n", f, allocs);
    EXPECT_EQ(out.tracks.size(), std::size_t(people)) << f;
    EXPECT_TRUE(out.ended.empty()) << f;
  }
  *flow_frames = dynamic_cast<MdpTracker&>(*tr).flow_tracked();
  return during;
}

TEST(MdpHotPath, DoesNotAllocateOnceWarmWithoutPixels) {
  long flow = 0;
  EXPECT_EQ(warm_allocations(false, &flow), 0);
  EXPECT_EQ(flow, 0);
}

TEST(MdpHotPath, WithPixelsOnlyOpenCvsFlowAllocatesAndNothingGrows) {
  long flow = 0;
  std::vector<long> flow_allocs;
  const long n = warm_allocations(true, &flow, &flow_allocs);
  EXPECT_GT(flow, 12 * 10) << "the flow must have carried the targets";
  EXPECT_EQ(n, 0) << "allocations in the warm frames without flow (grey image and tracker buffers reused)";
  ASSERT_EQ(flow_allocs.size(), 10u);
  // Same work every flow frame -> the same count: nothing accumulates.
  for (long a : flow_allocs) EXPECT_EQ(a, flow_allocs.front());
}

}  // namespace
}  // namespace cuetrack
