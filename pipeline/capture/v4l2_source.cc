#include "pipeline/capture/v4l2_source.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "pipeline/capture/reconnect.h"

namespace cuetrack {
namespace {

constexpr int kPollSliceMs = 50;        // interrupt() is noticed within this
constexpr int kMaxCorruptInARow = 100;  // then the device counts as failed

bool is_jpeg(std::uint32_t f) { return f == V4L2_PIX_FMT_MJPEG || f == V4L2_PIX_FMT_JPEG; }

// Errors that a retry can fix: the device is gone, busy or hiccuped.
bool transient(int err) {
  return err == ENODEV || err == ENOENT || err == ENXIO || err == EIO || err == EBUSY || err == EAGAIN ||
         err == ETIMEDOUT || err == EPIPE || err == ESHUTDOWN;
}

std::string cstr(const std::uint8_t* s, std::size_t n) {
  return std::string(reinterpret_cast<const char*>(s), strnlen(reinterpret_cast<const char*>(s), n));
}

}  // namespace

std::string fourcc_name(std::uint32_t f) {
  std::string s;
  for (int i = 0; i < 4; ++i) {
    const char c = char((f >> (8 * i)) & 0xff);
    s += (c >= 32 && c < 127) ? c : '?';
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

V4l2Source::V4l2Source(SourceConfig cfg, std::shared_ptr<V4l2Device> dev) : cfg_(std::move(cfg)), dev_(std::move(dev)) {
  validate(cfg_);  // source.buffers in [2, 32], the timeouts >= 1, ...: the schema's ranges
  try {
    start();
  } catch (...) {
    stop();
    throw;
  }
}

V4l2Source::~V4l2Source() { stop(); }

void V4l2Source::fail(const std::string& what, int err) const {
  const std::string msg = cfg_.uri + ": " + what + " (" + std::strerror(err) + ")";
  if (transient(err)) throw SourceLost(msg);
  throw InputError(msg);
}

void V4l2Source::start() {
  fd_ = dev_->open(cfg_.uri.c_str(), O_RDWR | O_NONBLOCK);
  if (fd_ < 0) {
    const int e = errno;
    if (e == ENOENT) throw SourceLost(cfg_.uri + ": no such device (not plugged in?)");
    fail("cannot open", e);
  }

  v4l2_capability cap{};
  if (dev_->ioctl(fd_, VIDIOC_QUERYCAP, &cap) < 0) {
    const int e = errno;
    if (e == ENOTTY || e == EINVAL) throw InputError(cfg_.uri + ": not a V4L2 device");
    fail("VIDIOC_QUERYCAP failed", e);
  }
  const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  format_.card = cstr(cap.card, sizeof cap.card);
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE))
    throw InputError(cfg_.uri + ": '" + format_.card + "' is not a video capture device");
  if (!(caps & V4L2_CAP_STREAMING))
    throw InputError(cfg_.uri + ": '" + format_.card + "' does not support streaming I/O (mmap)");

  // Formats on offer.
  std::vector<std::uint32_t> offered;
  for (std::uint32_t i = 0; i < 256; ++i) {
    v4l2_fmtdesc d{};
    d.index = i;
    d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (dev_->ioctl(fd_, VIDIOC_ENUM_FMT, &d) < 0) {
      if (errno == EINVAL) break;
      fail("VIDIOC_ENUM_FMT failed", errno);
    }
    offered.push_back(d.pixelformat);
  }
  auto has = [&](std::uint32_t f) { return std::find(offered.begin(), offered.end(), f) != offered.end(); };
  std::vector<std::uint32_t> order;
  if (cfg_.pixel_format == "yuyv")
    order = {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_JPEG};
  else
    order = {V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_JPEG, V4L2_PIX_FMT_YUYV};
  std::uint32_t want = 0;
  for (std::uint32_t f : order)
    if (has(f)) {
      want = f;
      break;
    }
  if (!want) {
    std::string list;
    for (std::uint32_t f : offered) list += (list.empty() ? "" : ", ") + fourcc_name(f);
    throw InputError(cfg_.uri + ": '" + format_.card + "' offers " + (list.empty() ? "no formats" : list) +
                     "; cuetrack decodes MJPG and YUYV only");
  }
  if (cfg_.pixel_format != "auto" && (want == V4L2_PIX_FMT_YUYV) != (cfg_.pixel_format == "yuyv"))
    format_.note = cfg_.pixel_format + " not offered, using " + fourcc_name(want);

  // Size: keep the driver's current one unless asked.
  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (dev_->ioctl(fd_, VIDIOC_G_FMT, &fmt) < 0) fail("VIDIOC_G_FMT failed", errno);
  fmt.fmt.pix.pixelformat = want;
  if (cfg_.width > 0) fmt.fmt.pix.width = std::uint32_t(cfg_.width);
  if (cfg_.height > 0) fmt.fmt.pix.height = std::uint32_t(cfg_.height);
  fmt.fmt.pix.field = V4L2_FIELD_ANY;
  fmt.fmt.pix.bytesperline = 0;
  fmt.fmt.pix.sizeimage = 0;
  if (dev_->ioctl(fd_, VIDIOC_S_FMT, &fmt) < 0) fail("VIDIOC_S_FMT " + fourcc_name(want) + " failed", errno);
  const v4l2_pix_format& pix = fmt.fmt.pix;
  if (pix.pixelformat != V4L2_PIX_FMT_YUYV && !is_jpeg(pix.pixelformat))
    throw InputError(cfg_.uri + ": driver answered S_FMT " + fourcc_name(want) + " with " +
                     fourcc_name(pix.pixelformat) + ", which cuetrack cannot decode");
  if (pix.width == 0 || pix.height == 0 || pix.width > 16384 || pix.height > 16384)
    throw InputError(cfg_.uri + ": driver reports an invalid size " + std::to_string(pix.width) + "x" +
                     std::to_string(pix.height));
  format_.fourcc = pix.pixelformat;
  format_.width = int(pix.width);
  format_.height = int(pix.height);
  format_.bytesperline = int(pix.bytesperline);
  if (format_.fourcc == V4L2_PIX_FMT_YUYV && format_.bytesperline < format_.width * 2)
    format_.bytesperline = format_.width * 2;
  format_.sizeimage = pix.sizeimage;
  if ((cfg_.width > 0 && cfg_.width != format_.width) || (cfg_.height > 0 && cfg_.height != format_.height)) {
    const std::string n = "asked " + std::to_string(cfg_.width) + "x" + std::to_string(cfg_.height) + ", got " +
                          std::to_string(format_.width) + "x" + std::to_string(format_.height);
    format_.note += (format_.note.empty() ? "" : "; ") + n;
  }

  // Rate.
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (dev_->ioctl(fd_, VIDIOC_G_PARM, &parm) == 0) {
    if (cfg_.fps > 0 && (parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
      parm.parm.capture.timeperframe.numerator = 1000;
      parm.parm.capture.timeperframe.denominator = std::uint32_t(std::lround(cfg_.fps * 1000));
      if (dev_->ioctl(fd_, VIDIOC_S_PARM, &parm) < 0) {
        const int e = errno;
        if (e == ENODEV || e == EIO) fail("VIDIOC_S_PARM failed", e);
        // Some drivers advertise TIMEPERFRAME and still refuse: keep their rate.
        format_.note += (format_.note.empty() ? "" : "; ") + std::string("S_PARM refused (") + std::strerror(e) + ")";
        parm = {};
        parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        if (dev_->ioctl(fd_, VIDIOC_G_PARM, &parm) < 0) parm = {};
      }
    }
    const auto& t = parm.parm.capture.timeperframe;
    if (t.numerator > 0 && t.denominator > 0) format_.fps = double(t.denominator) / t.numerator;
  } else if (errno == ENODEV || errno == EIO) {
    fail("VIDIOC_G_PARM failed", errno);
  }  // else the driver has no rate control: fps stays unknown
  if (cfg_.fps > 0 && std::fabs(format_.fps - cfg_.fps) > 0.01 * cfg_.fps) {
    std::ostringstream n;
    n << "asked " << cfg_.fps << " fps, got ";
    if (format_.fps > 0)
      n << format_.fps;
    else
      n << "unknown";
    format_.note += (format_.note.empty() ? "" : "; ") + n.str();
  }

  // Buffers.
  v4l2_requestbuffers req{};
  req.count = std::uint32_t(cfg_.buffers);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (dev_->ioctl(fd_, VIDIOC_REQBUFS, &req) < 0) {
    if (errno == EINVAL) throw InputError(cfg_.uri + ": does not support mmap streaming");
    fail("VIDIOC_REQBUFS failed", errno);
  }
  if (req.count < 1) throw SourceLost(cfg_.uri + ": driver granted no buffers");
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (dev_->ioctl(fd_, VIDIOC_QUERYBUF, &b) < 0) fail("VIDIOC_QUERYBUF failed", errno);
    void* a = dev_->mmap(b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, off_t(b.m.offset));
    if (a == MAP_FAILED) fail("mmap of buffer " + std::to_string(i) + " failed", errno);
    maps_.push_back({a, b.length});
  }
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (dev_->ioctl(fd_, VIDIOC_QBUF, &b) < 0) fail("VIDIOC_QBUF failed", errno);
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (dev_->ioctl(fd_, VIDIOC_STREAMON, &type) < 0) fail("VIDIOC_STREAMON failed", errno);
  streaming_ = true;
}

void V4l2Source::stop() noexcept {
  if (fd_ < 0) return;
  if (streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    dev_->ioctl(fd_, VIDIOC_STREAMOFF, &type);  // fails harmlessly on an unplugged device
    streaming_ = false;
  }
  for (const Mapping& m : maps_) dev_->munmap(m.addr, m.length);
  maps_.clear();
  v4l2_requestbuffers req{};
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  dev_->ioctl(fd_, VIDIOC_REQBUFS, &req);  // count 0: free
  dev_->close(fd_);
  fd_ = -1;
}

bool V4l2Source::read(FramePacket& p) {
  using clock = std::chrono::steady_clock;
  const int timeout = first_ ? std::max(cfg_.read_timeout_ms, cfg_.open_timeout_ms) : cfg_.read_timeout_ms;
  const auto deadline = clock::now() + std::chrono::milliseconds(timeout);
  while (!interrupted_.load()) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - clock::now()).count();
    if (left <= 0)
      throw SourceLost(cfg_.uri + ": no frame within " + std::to_string(timeout) + " ms (read_timeout_ms)");
    short rev = 0;
    const int r = dev_->poll(fd_, POLLIN, &rev, int(std::min<long long>(left, kPollSliceMs)));
    if (r < 0) {
      if (errno == EINTR) continue;
      fail("poll failed", errno);
    }
    if (r == 0) continue;
    if (rev & POLLNVAL) throw SourceLost(cfg_.uri + ": descriptor no longer valid");
    // POLLERR: try DQBUF anyway, its errno says why (ENODEV when unplugged).
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (dev_->ioctl(fd_, VIDIOC_DQBUF, &b) < 0) {
      const int e = errno;
      if (e == EAGAIN && !(rev & (POLLERR | POLLHUP))) continue;
      if (e == ENODEV) throw SourceLost(cfg_.uri + ": device unplugged (" + std::strerror(e) + ")");
      if (e == EAGAIN) throw SourceLost(cfg_.uri + ": device reports an error (poll)");
      throw SourceLost(cfg_.uri + ": VIDIOC_DQBUF failed (" + std::strerror(e) + ")");
    }
    if (b.index >= maps_.size()) throw SourceLost(cfg_.uri + ": driver returned unknown buffer index");
    const auto now_steady = clock::now();
    const auto now_unix = std::chrono::system_clock::now();
    cv::Mat img;
    const auto* data = static_cast<const std::uint8_t*>(maps_[b.index].addr);
    const std::size_t used = std::min<std::size_t>(b.bytesused, maps_[b.index].length);
    if (!(b.flags & V4L2_BUF_FLAG_ERROR) && used > 0) {
      if (is_jpeg(format_.fourcc)) {
        try {
          img = cv::imdecode(cv::Mat(1, int(used), CV_8U, const_cast<std::uint8_t*>(data)), cv::IMREAD_COLOR);
        } catch (const cv::Exception&) {
          img.release();
        }
      } else if (used >= std::size_t(format_.bytesperline) * std::size_t(format_.height - 1) +
                             std::size_t(format_.width) * 2) {
        const cv::Mat yuyv(format_.height, format_.width, CV_8UC2, const_cast<std::uint8_t*>(data),
                           std::size_t(format_.bytesperline));
        cv::cvtColor(yuyv, img, cv::COLOR_YUV2BGR_YUYV);
      }
    }
    // The pixels are copied out: hand the buffer back to the driver.
    const std::uint32_t index = b.index;
    v4l2_buffer q{};
    q.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    q.memory = V4L2_MEMORY_MMAP;
    q.index = index;
    if (dev_->ioctl(fd_, VIDIOC_QBUF, &q) < 0) {
      const int e = errno;
      throw SourceLost(cfg_.uri + ": VIDIOC_QBUF failed (" + std::strerror(e) + ")");
    }
    if (img.empty()) {
      ++corrupt_;
      if (++corrupt_run_ >= kMaxCorruptInARow)
        throw SourceLost(cfg_.uri + ": " + std::to_string(corrupt_run_) + " frames in a row could not be decoded");
      continue;
    }
    corrupt_run_ = 0;
    first_ = false;
    using namespace std::chrono;
    std::int64_t steady_ns = duration_cast<nanoseconds>(now_steady.time_since_epoch()).count();
    std::int64_t unix_ns = duration_cast<nanoseconds>(now_unix.time_since_epoch()).count();
    if ((b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC &&
        (b.timestamp.tv_sec || b.timestamp.tv_usec)) {
      // The driver's capture time (CLOCK_MONOTONIC, steady_clock's clock):
      // closer to the exposure than the dequeue.
      const std::int64_t ts = std::int64_t(b.timestamp.tv_sec) * 1000000000 + std::int64_t(b.timestamp.tv_usec) * 1000;
      if (ts <= steady_ns && steady_ns - ts < 10'000'000'000LL) {
        unix_ns -= steady_ns - ts;
        steady_ns = ts;
      }
    }
    p.capture_steady_ns = steady_ns;
    p.capture_unix_ns = unix_ns;
    p.frame = int(b.sequence) + 1;  // the device's own count; ReconnectingSource renumbers
    p.image = std::move(img);
    p.width = p.image.cols;
    p.height = p.image.rows;
    return true;
  }
  return false;
}

std::string V4l2Source::describe() const {
  std::ostringstream s;
  s << "v4l2 " << cfg_.uri << " (" << format_.card << ") " << fourcc_name(format_.fourcc) << " " << format_.width
    << "x" << format_.height;
  if (format_.fps > 0) s << " @" << format_.fps << " fps";
  if (!format_.note.empty()) s << " [" << format_.note << "]";
  return s.str();
}

std::unique_ptr<FrameSource> open_v4l2_source(const SourceConfig& cfg, std::shared_ptr<V4l2Device> dev,
                                              const Clock& clock) {
  validate(cfg);
  if (cfg.uri.empty()) throw InputError("source.uri: no device given");
  const ReconnectPolicy policy = ReconnectPolicy::of(cfg);
  return std::make_unique<ReconnectingSource>([cfg, dev] { return std::make_unique<V4l2Source>(cfg, dev); }, policy,
                                              "v4l2 " + cfg.uri, cfg.fps, clock);
}

}  // namespace cuetrack
