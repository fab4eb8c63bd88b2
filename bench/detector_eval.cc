// detector_eval: quality and speed of the built-in detector vs OpenCV HOG.
//
//   detector_eval [--seq DIR] [--video PATH] [--hog-frames N] [--no-hog]
//                 [--hog-scale S] [--video-frames N] [--threads N]
//                 [--set key=value ...]
//                 [--darknet-cfg F --darknet-weights F [--darknet-min-score S]]
//
// Quality: every frame of a MOTChallenge sequence with images and gt
// (default PETS09-S3MF1), one-to-one Hungarian matching at IoU >= 0.5,
// the built-in detector run from the first frame (so its background-model
// warm-up counts against it). Speed: milliseconds per frame on vtest.avi
// with cv::setNumThreads(N) (default 1). --set overrides a builtin key
// (scale, history, var_threshold, warmup_frames, aspect, min_height,
// max_height, min_fill, pad_x, pad_y) for tuning.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>
#include <opencv2/videoio.hpp>

#include "core/clock.h"
#include "core/error.h"
#include "core/mot_format.h"
#include "core/seqinfo.h"
#include "pipeline/detection/builtin.h"
#include "pipeline/detection/darknet.h"
#include "pipeline/detection/detection_eval.h"

using namespace cuetrack;

namespace {

double ms_since(Clock::time_point t0) { return steady_clock().ms_since(t0); }  // core/clock.h

// CPU time of this thread: on a shared machine wall time includes waiting
// for a core, CPU time does not (with one OpenCV thread they agree when idle).
double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

// HOG on the frame upscaled by `scale` (its 64x128 window cannot see people
// shorter than 128/scale pixels), boxes mapped back to the frame.
std::vector<Box> hog_detect(const cv::HOGDescriptor& hog, const cv::Mat& img, double scale) {
  std::vector<cv::Rect> found;
  std::vector<double> weights;
  cv::Mat in = img;
  if (scale != 1) cv::resize(img, in, cv::Size(), scale, scale, cv::INTER_LINEAR);
  // OpenCV's documented defaults for the people detector.
  hog.detectMultiScale(in, found, weights, 0, cv::Size(8, 8), cv::Size(), 1.05, 2.0);
  std::vector<Box> out;
  for (const cv::Rect& r : found)
    out.push_back(Box{r.x / scale, r.y / scale, r.width / scale, r.height / scale});
  return out;
}

// The window holds a margin around the person; OpenCV's peopledetect sample
// shrinks it like this before drawing.
std::vector<Box> hog_shrink(std::vector<Box> v) {
  for (Box& b : v) b = Box{b.x + 0.1 * b.w, b.y + 0.07 * b.h, 0.8 * b.w, 0.8 * b.h};
  return v;
}

void set_key(BuiltinDetectorConfig& c, const std::string& kv) {
  auto eq = kv.find('=');
  if (eq == std::string::npos) throw InputError("--set " + kv + ": expected key=value");
  std::string k = kv.substr(0, eq);
  double v = std::atof(kv.c_str() + eq + 1);
  std::map<std::string, double*> d{{"scale", &c.scale},           {"var_threshold", &c.var_threshold},
                                   {"aspect", &c.aspect},         {"min_height", &c.min_height},
                                   {"max_height", &c.max_height}, {"min_fill", &c.min_fill},
                                   {"pad_x", &c.pad_x},           {"pad_y", &c.pad_y},
                                   {"background_ratio", &c.background_ratio},
                                   {"max_learning_rate", &c.max_learning_rate}};
  if (auto it = d.find(k); it != d.end()) *it->second = v;
  else if (k == "history") c.history = int(v);
  else if (k == "warmup_frames") c.warmup_frames = int(v);
  else if (k == "persp_min_samples") c.persp_min_samples = int(v);
  else throw InputError("--set: unknown key '" + k + "'");
}

struct Quality {
  DetCounts counts;
  double ms = 0;
  double dw = 0, dh = 0, dx = 0, dy = 0;  // mean gt/det size ratios and centre offsets (matched)
  std::size_t frames = 0;
};

void print_quality(const char* name, const Quality& q) {
  std::printf("%-8s recall %.3f  precision %.3f  tp %zu fp %zu fn %zu  mean IoU %.3f  det/frame %.2f  ms/frame %.2f\n",
              name, q.counts.recall(), q.counts.precision(), q.counts.tp, q.counts.fp, q.counts.fn,
              q.counts.mean_iou(), double(q.counts.tp + q.counts.fp) / double(q.frames), q.ms / double(q.frames));
  if (q.counts.tp)
    std::printf("         matched: gt.w/det.w %.3f gt.h/det.h %.3f  (gt-det) centre dx/w %.3f dy/h %.3f\n",
                q.dw / q.counts.tp, q.dh / q.counts.tp, q.dx / q.counts.tp, q.dy / q.counts.tp);
}

void accumulate(Quality& q, const std::vector<Box>& gt, const std::vector<Box>& dets) {
  std::vector<std::pair<int, int>> pairs;
  q.counts += match_boxes(gt, dets, 0.5, &pairs);
  for (auto [g, d] : pairs) {
    const Box& a = gt[std::size_t(g)];
    const Box& b = dets[std::size_t(d)];
    q.dw += a.w / b.w;
    q.dh += a.h / b.h;
    q.dx += (a.cx() - b.cx()) / b.w;
    q.dy += (a.cy() - b.cy()) / b.h;
  }
  ++q.frames;
}

}  // namespace

int main(int argc, char** argv) try {
  std::string seq = std::string(CUETRACK_SHARED_DIR) + "/data/mot/PETS09-S3MF1";
  std::string video = CUETRACK_VTEST;
  int hog_frames = 100, video_frames = 0, threads = 1;
  double hog_scale = 1.0;
  DetectorConfig dcfg;  // --darknet-cfg/--darknet-weights: also score a user-supplied Darknet detector
  dcfg.kind = "darknet";
  dcfg.min_score = 0.3;
  bool hog_on = true;
  BuiltinDetectorConfig bcfg;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw InputError(a + ": missing value");
      return argv[++i];
    };
    if (a == "--seq") seq = next();
    else if (a == "--video") video = next();
    else if (a == "--hog-frames") hog_frames = std::atoi(next().c_str());
    else if (a == "--video-frames") video_frames = std::atoi(next().c_str());
    else if (a == "--threads") threads = std::atoi(next().c_str());
    else if (a == "--no-hog") hog_on = false;
    else if (a == "--hog-scale") hog_scale = std::atof(next().c_str());
    else if (a == "--set") set_key(bcfg, next());
    else if (a == "--darknet-cfg") dcfg.darknet.cfg = next();
    else if (a == "--darknet-weights") dcfg.darknet.weights = next();
    else if (a == "--darknet-min-score") dcfg.min_score = std::atof(next().c_str());
    else throw InputError("unknown argument '" + a + "' (see the header of bench/detector_eval.cc)");
  }
  cv::setNumThreads(threads);
  validate(bcfg);
  cv::HOGDescriptor hog;
  hog.setSVMDetector(cv::HOGDescriptor::getDefaultPeopleDetector());

  // ---- quality on the sequence
  SeqInfo si = read_seqinfo(seq + "/seqinfo.ini");
  std::vector<MotRow> gt_rows = read_mot_file(seq + "/gt/gt.txt");
  std::vector<std::vector<Box>> gt(std::size_t(si.length) + 1);
  for (const MotRow& r : gt_rows)
    if (r.frame >= 1 && r.frame <= si.length && r.conf != 0) gt[std::size_t(r.frame)].push_back(r.box);
  BuiltinDetector det(bcfg);
  std::unique_ptr<Detector> dark;
  if (!dcfg.darknet.cfg.empty()) dark = make_detector(dcfg);
  Quality qb, qh, qs, qd;
  for (int f = 1; f <= si.length; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "/%06d", f);
    std::string path = seq + "/" + si.im_dir + name + si.im_ext;
    cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
    if (img.empty()) throw InputError(path + ": cannot read image");
    auto t0 = steady_clock().now();
    std::vector<Detection> d = det.detect(img, f);
    qb.ms += ms_since(t0);
    std::vector<Box> boxes;
    for (const Detection& x : d) boxes.push_back(x.box);
    accumulate(qb, gt[std::size_t(f)], boxes);
    if (dark) {
      t0 = steady_clock().now();
      std::vector<Box> db;
      for (const Detection& x : dark->detect(img, f)) db.push_back(x.box);
      qd.ms += ms_since(t0);
      accumulate(qd, gt[std::size_t(f)], db);
    }
    if (hog_on) {
      t0 = steady_clock().now();
      std::vector<Box> h = hog_detect(hog, img, hog_scale);
      qh.ms += ms_since(t0);
      qs.ms = qh.ms;
      accumulate(qh, gt[std::size_t(f)], h);
      accumulate(qs, gt[std::size_t(f)], hog_shrink(h));
    }
  }
  std::printf("%s: %d frames, %zu gt boxes, IoU >= 0.5, %d thread(s)\n", si.name.c_str(), si.length, gt_rows.size(),
              threads);
  print_quality("builtin", qb);
  if (dark) {
    std::printf("darknet %s, min_score %.2f:\n", dcfg.darknet.weights.c_str(), dcfg.min_score);
    print_quality("darknet", qd);
  }
  if (hog_on) {
    std::printf("hog at %.2fx, raw windows / shrunk as in OpenCV's peopledetect sample:\n", hog_scale);
    print_quality("hog", qh);
    print_quality("hog-shr", qs);
  }
  double a = 0, b = 0;
  if (det.perspective(&a, &b)) std::printf("builtin perspective learnt: h = %.4f * y_bottom + %.2f\n", a, b);

  // ---- speed on the video
  cv::VideoCapture cap(video);
  if (!cap.isOpened()) {
    std::printf("%s: cannot open, speed not measured\n", video.c_str());
    return 0;
  }
  BuiltinDetector live(bcfg);
  cv::Mat frame;
  cv::Size size;
  double bms = 0, bcpu = 0, hms = 0, worst = 0;
  std::size_t n = 0, nd = 0, nh = 0, hn = 0;
  while ((video_frames <= 0 || int(n) < video_frames) && cap.read(frame)) {
    ++n;
    size = frame.size();
    auto t0 = steady_clock().now();
    double c0 = thread_cpu_ms();
    nd += live.detect(frame, int(n)).size();
    bcpu += thread_cpu_ms() - c0;
    double ms = ms_since(t0);
    bms += ms;
    if (n > 1) worst = std::max(worst, ms);
    if (hog_on && int(n) <= hog_frames) {
      t0 = steady_clock().now();
      nh += hog_detect(hog, frame, hog_scale).size();
      hms += ms_since(t0);
      ++hn;
    }
  }
  std::printf("%s: %zu frames %dx%d\n", video.c_str(), n, size.width, size.height);
  std::printf("builtin  ms/frame %.2f (worst %.2f, cpu %.2f)  det/frame %.2f\n", bms / double(n), worst,
              bcpu / double(n), double(nd) / double(n));
  if (hog_on && hn)
    std::printf("hog %.2fx ms/frame %.2f  det/frame %.2f  (first %zu frames)\n", hog_scale, hms / double(hn), double(nh) / double(hn), hn);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "detector_eval: %s\n", e.what());
  return 1;
}
