// V4L2 capture through the ioctl interface (linux/videodev2.h), mmap
// streaming I/O:
//
//   open -> QUERYCAP (capture + streaming?) -> ENUM_FMT -> S_FMT (MJPEG or
//   YUYV, size) -> G_PARM/S_PARM (rate) -> REQBUFS/QUERYBUF/mmap -> QBUF all
//   -> STREAMON -> { poll, DQBUF, decode, QBUF } ... -> STREAMOFF, munmap
//
// MJPEG frames decode with cv::imdecode, YUYV with COLOR_YUV2BGR_YUYV
// (honouring bytesperline). The syscalls go through V4l2Device so tests run
// this code against SimulatedV4l2Device (v4l2_sim.h).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/capture/source.h"
#include "pipeline/capture/v4l2_device.h"

namespace cuetrack {

// What was negotiated with the driver.
struct V4l2Format {
  std::uint32_t fourcc = 0;
  int width = 0, height = 0;
  int bytesperline = 0;
  std::uint32_t sizeimage = 0;
  double fps = 0;      // 0 when the driver does not report a rate
  std::string card;    // QUERYCAP card name
  std::string note;    // why the format differs from the request, if it does
};

// "MJPG", "YUYV", ...
std::string fourcc_name(std::uint32_t fourcc);

class V4l2Source final : public FrameSource {
 public:
  // Opens cfg.uri, negotiates and starts streaming. From the source's
  // config (SourceConfig, source.h: their defaults, ranges and docs) it reads
  // uri (the device), pixel_format, width, height and fps (0: the driver's
  // current), buffers, read_timeout_ms (no frame for this long: SourceLost)
  // and open_timeout_ms (the first frame after STREAMON may take this long).
  // Throws SourceLost when the device is absent, busy or fails (worth
  // retrying), InputError for a value out of its range (validate(), naming
  // source.<key>) or when it is not a streaming capture device or offers
  // neither MJPEG nor YUYV.
  V4l2Source(SourceConfig cfg, std::shared_ptr<V4l2Device> dev);
  ~V4l2Source() override;
  V4l2Source(const V4l2Source&) = delete;
  V4l2Source& operator=(const V4l2Source&) = delete;

  // Throws SourceLost when the device goes away, fails or sends nothing for
  // read_timeout_ms. Corrupt frames are skipped (see corrupt_frames()).
  // Returns false only after interrupt().
  bool read(FramePacket& p) override;
  bool live() const override { return true; }
  double fps() const override { return format_.fps; }
  std::string describe() const override;
  void interrupt() override { interrupted_.store(true); }

  const V4l2Format& format() const { return format_; }
  std::uint64_t corrupt_frames() const { return corrupt_; }

 private:
  void start();
  void stop() noexcept;
  [[noreturn]] void fail(const std::string& what, int err) const;

  struct Mapping {
    void* addr = nullptr;
    std::size_t length = 0;
  };
  SourceConfig cfg_;
  std::shared_ptr<V4l2Device> dev_;
  int fd_ = -1;
  bool streaming_ = false;
  std::vector<Mapping> maps_;
  V4l2Format format_;
  std::atomic<bool> interrupted_{false};
  bool first_ = true;
  std::uint64_t corrupt_ = 0;
  int corrupt_run_ = 0;
};

// A V4L2 source from the configuration (device = cfg.uri), wrapped in a
// ReconnectingSource per cfg.reconnect* whose backoff waits on `clock`.
// Throws InputError for bad configuration, or when the device cannot be
// opened and reconnect is off.
std::unique_ptr<FrameSource> open_v4l2_source(const SourceConfig& cfg, std::shared_ptr<V4l2Device> dev,
                                              const Clock& clock = steady_clock());

}  // namespace cuetrack
