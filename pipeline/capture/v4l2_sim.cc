#include "pipeline/capture/v4l2_sim.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"

namespace cuetrack {

struct SimulatedV4l2Device::Buffer {
  std::vector<std::uint8_t> mem;
  bool queued = false;
  std::uint32_t bytesused = 0;
  std::uint32_t flags = 0;
  std::uint32_t sequence = 0;
  timeval timestamp{};
};

namespace {

constexpr off_t kOffsetStep = off_t(1) << 24;  // mmap offset of buffer i: i * kOffsetStep

bool is_jpeg(std::uint32_t f) { return f == V4L2_PIX_FMT_MJPEG || f == V4L2_PIX_FMT_JPEG; }

std::uint8_t clamp8(double v) { return std::uint8_t(std::clamp(std::lround(v), 0L, 255L)); }

// BGR -> packed YUYV, BT.601 limited range (what COLOR_YUV2BGR_YUYV inverts).
void bgr_to_yuyv(const cv::Mat& bgr, std::uint8_t* out, int bytesperline) {
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3b* row = bgr.ptr<cv::Vec3b>(y);
    std::uint8_t* o = out + std::size_t(y) * std::size_t(bytesperline);
    for (int x = 0; x + 1 < bgr.cols; x += 2) {
      double yy[2], cb = 0, cr = 0;
      for (int k = 0; k < 2; ++k) {
        const double b = row[x + k][0], g = row[x + k][1], r = row[x + k][2];
        yy[k] = 16 + (65.481 * r + 128.553 * g + 24.966 * b) / 255.0;
        cb += 128 + (-37.797 * r - 74.203 * g + 112.0 * b) / 255.0;
        cr += 128 + (112.0 * r - 93.786 * g - 18.214 * b) / 255.0;
      }
      o[2 * x + 0] = clamp8(yy[0]);
      o[2 * x + 1] = clamp8(cb / 2);
      o[2 * x + 2] = clamp8(yy[1]);
      o[2 * x + 3] = clamp8(cr / 2);
    }
  }
}

void copy_name(std::uint8_t* dst, std::size_t n, const std::string& s) {
  std::memset(dst, 0, n);
  std::memcpy(dst, s.data(), std::min(n - 1, s.size()));
}

}  // namespace

SimScene sim_colour_bars() {
  return [](std::uint64_t) {
    cv::Mat img(240, 320, CV_8UC3);
    const cv::Scalar colours[4] = {{0, 0, 255}, {0, 255, 0}, {255, 0, 0}, {255, 255, 255}};
    for (int i = 0; i < 4; ++i) img(cv::Rect(i * 80, 0, 80, 240)).setTo(colours[i]);
    return img;
  };
}

SimScene sim_video_scene(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw InputError(path + ": no such video file for the simulated camera");
  auto cap = std::make_shared<cv::VideoCapture>(path);
  if (!cap->isOpened()) throw InputError(path + ": cannot open video file for the simulated camera");
  return [cap, path](std::uint64_t) {
    cv::Mat img;
    if (!cap->read(img) || img.empty()) {
      cap->set(cv::CAP_PROP_POS_FRAMES, 0);
      if (!cap->read(img) || img.empty()) img = cv::Mat(240, 320, CV_8UC3, cv::Scalar(0, 0, 0));
    }
    return img;
  };
}

std::shared_ptr<V4l2Device> simulated_camera(const std::string& uri) {
  if (uri.rfind("sim:", 0) != 0) throw InputError(uri + ": not a simulated camera (expected sim:bars or sim:<video>)");
  const std::string what = uri.substr(4);
  if (what.empty()) throw InputError("source.uri: '" + uri + "': expected sim:bars or sim:<video file>");
  SimCameraConfig c;
  c.path = uri;
  c.paced = true;
  c.card = "cuetrack simulated camera (" + what + ")";
  c.scene = what == "bars" ? sim_colour_bars() : sim_video_scene(what);
  return std::make_shared<SimulatedV4l2Device>(std::move(c));
}

SimulatedV4l2Device::SimulatedV4l2Device(SimCameraConfig cfg) : cfg_(std::move(cfg)) {
  if (!cfg_.scene) cfg_.scene = sim_colour_bars();
  if (cfg_.sizes.empty()) cfg_.sizes = {{640, 480}};
  if (cfg_.rates.empty()) cfg_.rates = {30};
  fill_format(fmt_, cfg_.formats.empty() ? V4L2_PIX_FMT_YUYV : cfg_.formats[0], cfg_.sizes[0].first,
              cfg_.sizes[0].second);
  tpf_num_ = 1000;
  tpf_den_ = std::uint32_t(std::lround(cfg_.rates[0] * 1000));
}

SimulatedV4l2Device::~SimulatedV4l2Device() = default;

void SimulatedV4l2Device::fill_format(v4l2_pix_format& f, std::uint32_t fourcc, int w, int h) const {
  f = {};
  f.width = std::uint32_t(w);
  f.height = std::uint32_t(h);
  f.pixelformat = fourcc;
  f.field = V4L2_FIELD_NONE;
  if (is_jpeg(fourcc)) {
    f.bytesperline = 0;
    f.sizeimage = std::uint32_t(w * h * 2);
    f.colorspace = V4L2_COLORSPACE_JPEG;
  } else {
    // YUYV, or whatever else the device pretends to offer: 2 bytes a pixel.
    f.bytesperline = std::uint32_t(w * 2 + cfg_.stride_padding);
    f.sizeimage = f.bytesperline * std::uint32_t(h);
    f.colorspace = V4L2_COLORSPACE_SMPTE170M;
  }
}

int SimulatedV4l2Device::dead_errno(int fd) const {
  auto it = fds_.find(fd);
  if (it == fds_.end()) return EBADF;
  if (!plugged_) return unplug_errno_;
  if (it->second.generation != generation_) return ENODEV;
  return 0;
}

int SimulatedV4l2Device::open(const char* path, int flags) {
  (void)flags;
  std::lock_guard lk(mu_);
  if (!path || cfg_.path != path) {
    errno = ENOENT;
    return -1;
  }
  if (!plugged_) {
    errno = unplug_errno_ == ENODEV ? ENOENT : unplug_errno_;
    return -1;
  }
  const int fd = next_fd_++;
  fds_[fd].generation = generation_;
  ++opens_;
  return fd;
}

void SimulatedV4l2Device::free_buffers() {
  bufs_.clear();  // mappings keep their memory alive until munmap
  queue_.clear();
  streaming_ = false;
  owner_ = -1;
}

int SimulatedV4l2Device::close(int fd) {
  std::lock_guard lk(mu_);
  if (!fds_.erase(fd)) {
    errno = EBADF;
    return -1;
  }
  if (owner_ == fd) free_buffers();
  cv_.notify_all();
  return 0;
}

bool SimulatedV4l2Device::frame_ready(std::chrono::steady_clock::time_point now) const {
  if (!streaming_ || queue_.empty() || stalled_) return false;
  return !cfg_.paced || now >= next_ready_;
}

void SimulatedV4l2Device::produce(Buffer& b, std::unique_lock<std::mutex>& lk) {
  (void)lk;
  const std::uint64_t seq = seq_++;
  b.sequence = std::uint32_t(seq);
  b.flags = V4L2_BUF_FLAG_MAPPED | V4L2_BUF_FLAG_DONE | V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
  const auto now = std::chrono::steady_clock::now().time_since_epoch();
  const auto us = std::chrono::duration_cast<std::chrono::microseconds>(now).count();
  b.timestamp.tv_sec = time_t(us / 1000000);
  b.timestamp.tv_usec = suseconds_t(us % 1000000);
  const int w = int(fmt_.width), h = int(fmt_.height);
  if (corrupt_ > 0) {
    --corrupt_;
    if (is_jpeg(fmt_.pixelformat)) {
      const std::size_t n = std::min<std::size_t>(b.mem.size(), 1000);
      for (std::size_t i = 0; i < n; ++i) b.mem[i] = std::uint8_t(i * 37 + 11);
      b.bytesused = std::uint32_t(n);
    } else {
      b.flags |= V4L2_BUF_FLAG_ERROR;
      b.bytesused = fmt_.sizeimage;
    }
    return;
  }
  cv::Mat img = cfg_.scene(seq);
  if (img.empty()) img = cv::Mat(h, w, CV_8UC3, cv::Scalar(0, 0, 0));
  if (img.channels() == 1) cv::cvtColor(img, img, cv::COLOR_GRAY2BGR);
  if (img.cols != w || img.rows != h) cv::resize(img, img, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  if (is_jpeg(fmt_.pixelformat)) {
    std::vector<std::uint8_t> jpg;
    cv::imencode(".jpg", img, jpg, {cv::IMWRITE_JPEG_QUALITY, cfg_.jpeg_quality});
    const std::size_t n = std::min(jpg.size(), b.mem.size());
    std::memcpy(b.mem.data(), jpg.data(), n);
    b.bytesused = std::uint32_t(n);
  } else {
    bgr_to_yuyv(img, b.mem.data(), int(fmt_.bytesperline));
    b.bytesused = fmt_.sizeimage;
  }
}

int SimulatedV4l2Device::ioctl(int fd, unsigned long request, void* arg) {
  std::unique_lock lk(mu_);
  if (const int e = dead_errno(fd)) {
    errno = e;
    return -1;
  }
  if (!arg && request != VIDIOC_LOG_STATUS) {
    errno = EFAULT;
    return -1;
  }
  const int e = do_ioctl(fd, request, arg, lk);
  if (e) {
    errno = e;
    return -1;
  }
  return 0;
}

int SimulatedV4l2Device::do_ioctl(int fd, unsigned long request, void* arg, std::unique_lock<std::mutex>& lk) {
  const double rate_now = tpf_num_ ? double(tpf_den_) / tpf_num_ : 0;
  switch (request) {
    case VIDIOC_QUERYCAP: {
      auto* c = static_cast<v4l2_capability*>(arg);
      *c = {};
      copy_name(c->driver, sizeof c->driver, "cuetrack-sim");
      copy_name(c->card, sizeof c->card, cfg_.card);
      copy_name(c->bus_info, sizeof c->bus_info, "platform:sim");
      c->version = 0x060100;
      std::uint32_t caps = 0;
      if (cfg_.capture) caps |= V4L2_CAP_VIDEO_CAPTURE;
      if (cfg_.streaming) caps |= V4L2_CAP_STREAMING;
      c->device_caps = caps;
      c->capabilities = caps | V4L2_CAP_DEVICE_CAPS;
      return 0;
    }
    case VIDIOC_ENUM_FMT: {
      auto* f = static_cast<v4l2_fmtdesc*>(arg);
      if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || !cfg_.capture) return EINVAL;
      if (f->index >= cfg_.formats.size()) return EINVAL;
      const std::uint32_t fourcc = cfg_.formats[f->index];
      const std::uint32_t index = f->index;
      *f = {};
      f->index = index;
      f->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      f->pixelformat = fourcc;
      f->flags = is_jpeg(fourcc) ? V4L2_FMT_FLAG_COMPRESSED : 0;
      std::string d;
      for (int i = 0; i < 4; ++i) d += char((fourcc >> (8 * i)) & 0xff);
      copy_name(f->description, sizeof f->description, d);
      return 0;
    }
    case VIDIOC_G_FMT: {
      auto* f = static_cast<v4l2_format*>(arg);
      if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || !cfg_.capture) return EINVAL;
      f->fmt.pix = fmt_;
      return 0;
    }
    case VIDIOC_TRY_FMT:
    case VIDIOC_S_FMT: {
      auto* f = static_cast<v4l2_format*>(arg);
      if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || !cfg_.capture) return EINVAL;
      if (request == VIDIOC_S_FMT && !bufs_.empty()) return EBUSY;
      std::uint32_t fourcc = f->fmt.pix.pixelformat;
      if (std::find(cfg_.formats.begin(), cfg_.formats.end(), fourcc) == cfg_.formats.end())
        fourcc = cfg_.formats.empty() ? fmt_.pixelformat : cfg_.formats[0];  // drivers substitute, not fail
      const int rw = int(f->fmt.pix.width), rh = int(f->fmt.pix.height);
      auto best = cfg_.sizes[0];
      long best_d = -1;
      for (const auto& s : cfg_.sizes) {
        const long d = std::labs(long(s.first) - rw) + std::labs(long(s.second) - rh);
        if (best_d < 0 || d < best_d) best = s, best_d = d;
      }
      v4l2_pix_format pf;
      fill_format(pf, fourcc, best.first, best.second);
      f->fmt.pix = pf;
      if (request == VIDIOC_S_FMT) fmt_ = pf;
      return 0;
    }
    case VIDIOC_G_PARM:
    case VIDIOC_S_PARM: {
      auto* p = static_cast<v4l2_streamparm*>(arg);
      if (p->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || !cfg_.capture) return EINVAL;
      if (request == VIDIOC_S_PARM && cfg_.s_parm_errno) return cfg_.s_parm_errno;
      if (request == VIDIOC_S_PARM && cfg_.timeperframe) {
        if (streaming_) return EBUSY;
        const auto& t = p->parm.capture.timeperframe;
        if (t.numerator > 0 && t.denominator > 0) {
          const double want = double(t.denominator) / t.numerator;
          double best = cfg_.rates[0];
          for (double r : cfg_.rates)
            if (std::fabs(r - want) < std::fabs(best - want)) best = r;
          tpf_num_ = 1000;
          tpf_den_ = std::uint32_t(std::lround(best * 1000));
        }
      }
      p->parm.capture = {};
      p->parm.capture.capability = cfg_.timeperframe ? V4L2_CAP_TIMEPERFRAME : 0;
      p->parm.capture.timeperframe.numerator = tpf_num_;
      p->parm.capture.timeperframe.denominator = tpf_den_;
      p->parm.capture.readbuffers = 0;
      (void)rate_now;
      return 0;
    }
    case VIDIOC_REQBUFS: {
      auto* r = static_cast<v4l2_requestbuffers*>(arg);
      if (r->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || r->memory != V4L2_MEMORY_MMAP || !cfg_.streaming) return EINVAL;
      if (owner_ != -1 && owner_ != fd) return EBUSY;
      if (streaming_) return EBUSY;
      free_buffers();
      if (r->count == 0) return 0;
      const std::uint32_t n = std::clamp<std::uint32_t>(r->count, 2, std::max(2u, cfg_.max_buffers));
      for (std::uint32_t i = 0; i < n; ++i) {
        auto b = std::make_shared<Buffer>();
        b->mem.assign(fmt_.sizeimage, 0);
        bufs_.push_back(std::move(b));
      }
      owner_ = fd;
      r->count = n;
      return 0;
    }
    case VIDIOC_QUERYBUF:
    case VIDIOC_QBUF:
    case VIDIOC_DQBUF: {
      auto* b = static_cast<v4l2_buffer*>(arg);
      if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP) return EINVAL;
      if (owner_ != fd) return bufs_.empty() ? EINVAL : EBUSY;
      if (request == VIDIOC_DQBUF) {
        if (fail_dqbuf_) {
          const int e = fail_dqbuf_;
          fail_dqbuf_ = 0;
          return e;
        }
        if (!streaming_) return EINVAL;
        const auto now = std::chrono::steady_clock::now();
        if (!frame_ready(now)) return EAGAIN;  // descriptors are non-blocking here
        const int index = queue_.front();
        queue_.erase(queue_.begin());
        Buffer& buf = *bufs_[std::size_t(index)];
        buf.queued = false;
        produce(buf, lk);
        if (cfg_.paced && rate_now > 0) {
          next_ready_ += std::chrono::duration_cast<std::chrono::steady_clock::duration>(
              std::chrono::duration<double>(1.0 / rate_now));
          if (next_ready_ < now) next_ready_ = now;  // a slow reader: the driver does not catch up
        }
        *b = {};
        b->index = std::uint32_t(index);
        b->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        b->memory = V4L2_MEMORY_MMAP;
        b->bytesused = buf.bytesused;
        b->flags = buf.flags;
        b->field = V4L2_FIELD_NONE;
        b->timestamp = buf.timestamp;
        b->sequence = buf.sequence;
        b->length = std::uint32_t(buf.mem.size());
        b->m.offset = std::uint32_t(index * kOffsetStep);
        return 0;
      }
      if (b->index >= bufs_.size()) return EINVAL;
      Buffer& buf = *bufs_[b->index];
      if (request == VIDIOC_QBUF) {
        if (buf.queued) return EINVAL;
        buf.queued = true;
        queue_.push_back(int(b->index));
        cv_.notify_all();
      }
      const std::uint32_t index = b->index;
      *b = {};
      b->index = index;
      b->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      b->memory = V4L2_MEMORY_MMAP;
      b->length = std::uint32_t(buf.mem.size());
      b->m.offset = std::uint32_t(off_t(index) * kOffsetStep);
      b->flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | (buf.queued ? V4L2_BUF_FLAG_QUEUED : 0);
      for (const auto& [addr, m] : maps_)
        if (m == bufs_[index]) b->flags |= V4L2_BUF_FLAG_MAPPED;
      return 0;
    }
    case VIDIOC_STREAMON:
    case VIDIOC_STREAMOFF: {
      const auto type = *static_cast<int*>(arg);
      if (type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return EINVAL;
      if (owner_ != fd) return bufs_.empty() ? EINVAL : EBUSY;
      if (request == VIDIOC_STREAMON) {
        if (!streaming_) ++streamons_;
        streaming_ = true;
        next_ready_ = std::chrono::steady_clock::now();
        cv_.notify_all();
      } else {
        streaming_ = false;
        for (int i : queue_) bufs_[std::size_t(i)]->queued = false;
        queue_.clear();
      }
      return 0;
    }
    default:
      return ENOTTY;
  }
}

void* SimulatedV4l2Device::mmap(std::size_t length, int prot, int flags, int fd, off_t offset) {
  (void)prot;
  std::lock_guard lk(mu_);
  if (const int e = dead_errno(fd)) {
    errno = e;
    return MAP_FAILED;
  }
  if (!(flags & MAP_SHARED) || owner_ != fd || offset % kOffsetStep != 0 || offset / kOffsetStep < 0 ||
      std::size_t(offset / kOffsetStep) >= bufs_.size()) {
    errno = EINVAL;
    return MAP_FAILED;
  }
  auto& b = bufs_[std::size_t(offset / kOffsetStep)];
  if (length == 0 || length > b->mem.size()) {
    errno = EINVAL;
    return MAP_FAILED;
  }
  void* addr = b->mem.data();
  if (maps_.count(addr)) {  // a second mapping of the same buffer: give a distinct address
    errno = EINVAL;
    return MAP_FAILED;
  }
  maps_[addr] = b;
  return addr;
}

int SimulatedV4l2Device::munmap(void* addr, std::size_t length) {
  (void)length;
  std::lock_guard lk(mu_);
  if (!maps_.erase(addr)) {
    errno = EINVAL;
    return -1;
  }
  return 0;
}

int SimulatedV4l2Device::poll(int fd, short events, short* revents, int timeout_ms) {
  std::unique_lock lk(mu_);
  using clock = std::chrono::steady_clock;
  const auto deadline = timeout_ms < 0 ? clock::time_point::max() : clock::now() + std::chrono::milliseconds(timeout_ms);
  while (true) {
    short got = 0;
    if (fds_.find(fd) == fds_.end()) {
      got = POLLNVAL;
    } else if (dead_errno(fd)) {
      got = POLLERR | POLLHUP;
    } else if (owner_ == fd && !streaming_) {
      got = POLLERR;
    } else if (owner_ == fd && frame_ready(clock::now())) {
      got = short(events & (POLLIN | POLLRDNORM));
    }
    if (got) {
      if (revents) *revents = got;
      return 1;
    }
    const auto now = clock::now();
    if (now >= deadline) {
      if (revents) *revents = 0;
      return 0;
    }
    auto until = deadline;
    if (cfg_.paced && streaming_ && !stalled_ && !queue_.empty() && next_ready_ < until) until = next_ready_;
    cv_.wait_until(lk, until);
  }
}

void SimulatedV4l2Device::unplug(int err) {
  std::lock_guard lk(mu_);
  plugged_ = false;
  unplug_errno_ = err ? err : ENODEV;
  cv_.notify_all();
}

void SimulatedV4l2Device::replug() {
  std::lock_guard lk(mu_);
  plugged_ = true;
  ++generation_;  // descriptors from before the unplug stay dead
  // The device came back with fresh driver state.
  bufs_.clear();
  queue_.clear();
  streaming_ = false;
  owner_ = -1;
  cv_.notify_all();
}

void SimulatedV4l2Device::stall(bool on) {
  std::lock_guard lk(mu_);
  stalled_ = on;
  cv_.notify_all();
}

void SimulatedV4l2Device::fail_next_dqbuf(int err) {
  std::lock_guard lk(mu_);
  fail_dqbuf_ = err;
}

void SimulatedV4l2Device::corrupt_next(int n) {
  std::lock_guard lk(mu_);
  corrupt_ = n;
}

int SimulatedV4l2Device::opens() const {
  std::lock_guard lk(mu_);
  return opens_;
}
int SimulatedV4l2Device::open_fds() const {
  std::lock_guard lk(mu_);
  return int(fds_.size());
}
int SimulatedV4l2Device::mappings() const {
  std::lock_guard lk(mu_);
  return int(maps_.size());
}
int SimulatedV4l2Device::streamons() const {
  std::lock_guard lk(mu_);
  return streamons_;
}
std::uint64_t SimulatedV4l2Device::frames() const {
  std::lock_guard lk(mu_);
  return seq_;
}
v4l2_pix_format SimulatedV4l2Device::format() const {
  std::lock_guard lk(mu_);
  return fmt_;
}
double SimulatedV4l2Device::rate() const {
  std::lock_guard lk(mu_);
  return tpf_num_ ? double(tpf_den_) / tpf_num_ : 0;
}

}  // namespace cuetrack
