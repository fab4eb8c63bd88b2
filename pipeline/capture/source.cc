#include "pipeline/capture/source.h"

#include <algorithm>
#include <chrono>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "core/registry.h"
#include "core/seqinfo.h"
#include "pipeline/capture/reconnect.h"
#include "pipeline/capture/v4l2_sim.h"
#include "pipeline/capture/v4l2_source.h"

namespace cuetrack {
namespace fs = std::filesystem;
namespace {

void stamp(FramePacket& p) {
  using namespace std::chrono;
  p.capture_unix_ns = duration_cast<nanoseconds>(system_clock::now().time_since_epoch()).count();
  p.capture_steady_ns = duration_cast<nanoseconds>(steady_clock::now().time_since_epoch()).count();
}

bool is_image_file(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp" || ext == ".ppm" || ext == ".tif" ||
         ext == ".tiff" || ext == ".webp";
}

std::vector<fs::path> list_images(const fs::path& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file() && is_image_file(e.path())) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

// Video files, RTSP/HTTP streams and V4L2 devices through OpenCV's videoio.
class VideoSource final : public FrameSource {
 public:
  VideoSource(const SourceConfig& cfg, int api, bool live)
      : uri_(cfg.uri), live_(live), loop_(cfg.loop), read_timeout_ms_(cfg.read_timeout_ms) {
    if (live) {
      // FFmpeg's own timeouts bound a connect and a read on a dead server.
      cap_.open(cfg.uri, api,
                {cv::CAP_PROP_OPEN_TIMEOUT_MSEC, cfg.open_timeout_ms, cv::CAP_PROP_READ_TIMEOUT_MSEC,
                 cfg.read_timeout_ms});
      if (!cap_.isOpened())
        throw SourceLost(cfg.uri + ": cannot open stream (unreachable, refused or not a stream; open_timeout_ms " +
                         std::to_string(cfg.open_timeout_ms) + ")");
    } else {
      cap_.open(cfg.uri, api);
      if (!cap_.isOpened()) throw InputError(cfg.uri + ": cannot open video file");
    }
    if (cfg.width > 0) cap_.set(cv::CAP_PROP_FRAME_WIDTH, cfg.width);
    if (cfg.height > 0) cap_.set(cv::CAP_PROP_FRAME_HEIGHT, cfg.height);
    if (cfg.fps > 0) cap_.set(cv::CAP_PROP_FPS, cfg.fps);
    fps_ = cap_.get(cv::CAP_PROP_FPS);
    if (!live_) length_ = int(cap_.get(cv::CAP_PROP_FRAME_COUNT));
  }
  bool read(FramePacket& p) override {
    cv::Mat img;
    const auto t0 = std::chrono::steady_clock::now();
    if (!cap_.read(img) || img.empty()) {
      if (live_) {
        const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0);
        if (ms.count() >= read_timeout_ms_ * 9 / 10)
          throw SourceLost(uri_ + ": no frame within " + std::to_string(read_timeout_ms_) + " ms (read_timeout_ms)");
        throw SourceLost(uri_ + ": stream ended or connection lost");
      }
      if (!loop_ || next_ == 1) return false;
      cap_.set(cv::CAP_PROP_POS_FRAMES, 0);
      if (!cap_.read(img) || img.empty()) return false;
      next_ = 1;  // as for image sequences: numbering restarts with the loop,
      ++segment_;  // in a new segment
    }
    stamp(p);
    p.frame = next_++;
    p.segment = segment_;
    p.image = std::move(img);
    p.width = p.image.cols;
    p.height = p.image.rows;
    return true;
  }
  bool live() const override { return live_; }
  double fps() const override { return fps_; }
  int length() const override { return loop_ ? -1 : length_; }
  std::string describe() const override { return (live_ ? "stream " : "video ") + uri_; }

 private:
  cv::VideoCapture cap_;
  std::string uri_;
  bool live_;
  bool loop_;
  int read_timeout_ms_;
  double fps_ = 0;
  int length_ = -1;
  int next_ = 1;
  int segment_ = 0;
};

// A folder of images in name order; frame i is the i-th image (1-based).
// Also serves MOTChallenge folders, with or without images.
class ImageSequenceSource final : public FrameSource {
 public:
  ImageSequenceSource(std::vector<fs::path> files, std::string what, double fps, bool loop, int length, int w, int h,
                      std::string seq_dir)
      : files_(std::move(files)), what_(std::move(what)), fps_(fps), loop_(loop), length_(length), width_(w),
        height_(h), seq_dir_(std::move(seq_dir)) {}

  bool read(FramePacket& p) override {
    int index = next_ - 1;
    if (index >= length_) {
      if (!loop_ || length_ == 0) return false;
      index = 0;
      // Loop restarts numbering too, so det.txt lookups stay aligned, in a
      // new segment.
      next_ = 1;
      ++segment_;
    }
    stamp(p);
    p.frame = next_++;
    p.segment = segment_;
    if (!files_.empty()) {
      p.image = cv::imread(files_[std::size_t(index)].string(), cv::IMREAD_COLOR);
      if (p.image.empty()) {
        const fs::path& f = files_[std::size_t(index)];
        std::error_code ec;
        // A folder moved away mid-run is not a corrupt image: say which.
        if (!fs::exists(f, ec))
          throw InputError(f.string() + ": missing (the image was there when the feed started; moved away or deleted?)");
        throw InputError(f.string() + ": cannot decode image");
      }
      p.width = p.image.cols;
      p.height = p.image.rows;
    } else {
      p.image.release();
      p.width = width_;
      p.height = height_;
    }
    return true;
  }
  bool live() const override { return false; }
  double fps() const override { return fps_; }
  int length() const override { return loop_ ? -1 : length_; }
  std::string sequence_dir() const override { return seq_dir_; }
  std::string describe() const override { return what_; }

 private:
  std::vector<fs::path> files_;
  std::string what_;
  double fps_;
  bool loop_;
  int length_;
  int width_, height_;
  std::string seq_dir_;
  int next_ = 1;
  int segment_ = 0;
};

std::unique_ptr<FrameSource> open_mot(const SourceConfig& cfg) {
  const fs::path dir(cfg.uri);
  SeqInfo info = read_seqinfo((dir / "seqinfo.ini").string());
  std::vector<fs::path> files = list_images(dir / info.im_dir);
  int length = info.length;
  if (!files.empty()) {
    if (length <= 0 || std::size_t(length) > files.size()) length = int(files.size());
    files.resize(std::size_t(length));
  } else if (length <= 0) {
    throw InputError((dir / "seqinfo.ini").string() + ": no images in " + info.im_dir +
                     "/ and no seqLength to run on detections alone");
  }
  std::string what = "MOTChallenge sequence " + info.name + (files.empty() ? " (no images)" : "");
  return std::make_unique<ImageSequenceSource>(std::move(files), what, info.frame_rate, cfg.loop, length, info.width,
                                               info.height, dir.string());
}

// Decorates a source: stops after max_frames and/or paces it at its fps on `clock`.
class ShapedSource final : public WrappedSource {
 public:
  ShapedSource(std::unique_ptr<FrameSource> inner, int max_frames, bool realtime, const Clock& clock)
      : WrappedSource(std::move(inner)), max_frames_(max_frames), realtime_(realtime), clock_(clock) {}
  bool read(FramePacket& p) override {
    if (max_frames_ > 0 && count_ >= max_frames_) return false;
    if (realtime_ && inner_->fps() > 0) {
      const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / inner_->fps()));
      if (count_ == 0) next_ = clock_.now();
      clock_.sleep_until(next_);
      next_ += period;
    }
    if (!inner_->read(p)) return false;
    ++count_;
    return true;
  }
  int length() const override {
    const int n = inner_->length();
    return max_frames_ > 0 && (n < 0 || n > max_frames_) ? max_frames_ : n;
  }

 private:
  int max_frames_;
  bool realtime_;
  const Clock& clock_;
  int count_ = 0;
  Clock::time_point next_;
};

std::unique_ptr<FrameSource> open_unshaped(const SourceConfig& cfg, const Clock& clock);

}  // namespace

std::string resolve_source_kind(const std::string& uri) {
  if (uri.find("://") != std::string::npos) return "stream";
  if (uri.rfind("sim:", 0) == 0) return "v4l2";  // simulated camera
  if (uri.rfind("/dev/video", 0) == 0) return "v4l2";
  std::error_code ec;
  if (fs::is_directory(uri, ec)) return is_mot_sequence(uri) ? "mot" : "images";
  if (fs::is_character_file(uri, ec)) return "v4l2";
  return "video";
}

std::string resolve_source_kind(const SourceConfig& cfg) {
  return cfg.kind == "auto" ? resolve_source_kind(cfg.uri) : cfg.kind;
}

bool source_has_pixels(const SourceConfig& cfg) {
  if (resolve_source_kind(cfg) != "mot") return true;
  const fs::path dir(cfg.uri);
  SeqInfo info;
  try {
    info = read_seqinfo((dir / "seqinfo.ini").string());
  } catch (const InputError&) {
    return true;  // not readable: opening the source says why
  }
  return !list_images(dir / info.im_dir).empty();
}

void validate(const SourceConfig& cfg) { validate_options("source", cfg); }

std::unique_ptr<FrameSource> open_source(const SourceConfig& cfg, const Clock& clock) {
  validate(cfg);
  auto src = open_unshaped(cfg, clock);
  if (cfg.max_frames == 0 && !cfg.realtime) return src;
  return std::make_unique<ShapedSource>(std::move(src), cfg.max_frames, cfg.realtime && !src->live(), clock);
}

namespace {

// The registry of source kinds: source_kinds() lists it, open_unshaped() opens from it.
struct SourceKind {
  const char* name;
  std::unique_ptr<FrameSource> (*open)(const SourceConfig&, const Clock&);
};
const SourceKind kSourceKinds[] = {
    {"video",
     [](const SourceConfig& cfg, const Clock&) -> std::unique_ptr<FrameSource> {
       std::error_code ec;
       if (!fs::exists(cfg.uri, ec)) throw InputError(cfg.uri + ": no such file or directory");
       if (fs::is_directory(cfg.uri, ec)) throw InputError(cfg.uri + ": is a directory, not a video file");
       return std::make_unique<VideoSource>(cfg, cv::CAP_ANY, false);
     }},
    {"images",
     [](const SourceConfig& cfg, const Clock&) -> std::unique_ptr<FrameSource> {
       std::error_code ec;
       if (!fs::exists(cfg.uri, ec)) throw InputError(cfg.uri + ": no such file or directory");
       auto files = list_images(cfg.uri);
       if (files.empty()) throw InputError(cfg.uri + ": no images (.jpg, .png, ...) in folder");
       const int n = int(files.size());
       return std::make_unique<ImageSequenceSource>(std::move(files), "image folder " + cfg.uri, 0.0, cfg.loop, n, 0,
                                                    0, std::string());
     }},
    {"mot",
     [](const SourceConfig& cfg, const Clock&) -> std::unique_ptr<FrameSource> {
       std::error_code ec;
       if (!fs::exists(cfg.uri, ec)) throw InputError(cfg.uri + ": no such file or directory");
       return open_mot(cfg);
     }},
    {"v4l2",
     [](const SourceConfig& cfg, const Clock& clock) {
       return open_v4l2_source(cfg, cfg.uri.rfind("sim:", 0) == 0 ? simulated_camera(cfg.uri) : system_v4l2_device(),
                               clock);
     }},
    {"stream",
     [](const SourceConfig& cfg, const Clock& clock) -> std::unique_ptr<FrameSource> {
       const ReconnectPolicy policy = ReconnectPolicy::of(cfg);
       return std::make_unique<ReconnectingSource>(
           [cfg] { return std::make_unique<VideoSource>(cfg, cv::CAP_FFMPEG, true); }, policy, "stream " + cfg.uri,
           cfg.fps, clock);
     }},
};

std::unique_ptr<FrameSource> open_unshaped(const SourceConfig& cfg, const Clock& clock) {
  if (cfg.uri.empty()) throw InputError("source.uri: no input given");
  return find_entry(kSourceKinds, resolve_source_kind(cfg), "source.kind").open(cfg, clock);
}
}  // namespace

std::vector<std::string> source_kinds() {
  std::vector<std::string> kinds{"auto"};
  for (const std::string& k : registry_names(kSourceKinds)) kinds.push_back(k);
  return kinds;
}

}  // namespace cuetrack
