// A simulated V4L2 capture driver behind the V4l2Device interface, so the
// real capture code (v4l2_source.h) runs on machines without a camera.
//
// It keeps the state a driver keeps: the negotiated format and rate, the
// buffer queue (REQBUFS/QUERYBUF/mmap, QBUF/DQBUF), streaming on/off, and
// answers poll() when a queued buffer holds a frame. Frames come from a
// scene function (synthetic images or a video file), encoded as YUYV
// (BT.601, limited range, as OpenCV decodes it) or JPEG for MJPEG.
// Faults: unplug() (calls on open descriptors fail with ENODEV or EIO,
// open() fails until replug()), stall() (no frames: poll() times out),
// fail_next_dqbuf(), corrupt_next() (undecodable MJPEG).
#pragma once

#include <linux/videodev2.h>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/capture/v4l2_device.h"

namespace cuetrack {

// BGR image for frame `seq` (0-based count of frames the device produced).
// Any size: the device resizes it to the negotiated one.
using SimScene = std::function<cv::Mat(std::uint64_t seq)>;

struct SimCameraConfig {
  std::string path = "/dev/video0";  // the only path open() accepts
  std::string card = "cuetrack simulated camera";
  std::vector<std::uint32_t> formats = {V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_YUYV};  // ENUM_FMT order
  std::vector<std::pair<int, int>> sizes = {{640, 480}, {320, 240}, {160, 120}};  // first is the default
  std::vector<double> rates = {30, 15, 5};                                      // first is the default
  bool capture = true;       // V4L2_CAP_VIDEO_CAPTURE
  bool streaming = true;     // V4L2_CAP_STREAMING
  bool timeperframe = true;  // S_PARM can set the rate
  int s_parm_errno = 0;      // S_PARM fails with this (a driver advertising TIMEPERFRAME and refusing)
  int stride_padding = 0;    // extra bytes after each YUYV row
  bool paced = false;        // frames at the negotiated rate; else one whenever a buffer is queued
  unsigned max_buffers = 8;
  int jpeg_quality = 90;
  SimScene scene;  // default: sim_colour_bars()
};

// Four vertical bars: red, green, blue, white (left to right), 320x240.
SimScene sim_colour_bars();
// Frames of a video file, looping. Throws InputError if it cannot be opened.
SimScene sim_video_scene(const std::string& path);

// A paced simulated camera for `source.uri: sim:bars` or `sim:<video file>`
// (kind v4l2; demos and live-path tests without hardware). Its device path
// is the URI itself. Throws InputError naming the URI for anything else.
std::shared_ptr<V4l2Device> simulated_camera(const std::string& uri);

class SimulatedV4l2Device final : public V4l2Device {
 public:
  explicit SimulatedV4l2Device(SimCameraConfig cfg = {});
  ~SimulatedV4l2Device() override;

  int open(const char* path, int flags) override;
  int close(int fd) override;
  int ioctl(int fd, unsigned long request, void* arg) override;
  void* mmap(std::size_t length, int prot, int flags, int fd, off_t offset) override;
  int munmap(void* addr, std::size_t length) override;
  int poll(int fd, short events, short* revents, int timeout_ms) override;

  // Faults (thread-safe, take effect on the next call).
  void unplug(int err = ENODEV);  // open descriptors die with err; open() fails (ENOENT for ENODEV)
  void replug();                  // open() works again; descriptors opened before stay dead
  void stall(bool on);            // frames stop (poll() times out) / resume
  void fail_next_dqbuf(int err);  // the next DQBUF fails once with err
  void corrupt_next(int n);       // the next n frames are garbage (MJPEG: not a JPEG; YUYV: ERROR flag)

  // What the driver saw.
  int opens() const;         // successful open() calls
  int open_fds() const;      // descriptors not closed yet
  int mappings() const;      // mmap()s not unmapped yet
  int streamons() const;     // successful STREAMON calls
  std::uint64_t frames() const;  // frames produced
  v4l2_pix_format format() const;
  double rate() const;

 private:
  struct Buffer;
  struct Fd {
    int generation = 0;
  };
  int dead_errno(int fd) const;  // 0 if fd is alive; needs mu_
  bool frame_ready(std::chrono::steady_clock::time_point now) const;
  int do_ioctl(int fd, unsigned long request, void* arg, std::unique_lock<std::mutex>& lk);
  void fill_format(v4l2_pix_format& f, std::uint32_t fourcc, int w, int h) const;
  void free_buffers();
  void produce(Buffer& b, std::unique_lock<std::mutex>& lk);

  SimCameraConfig cfg_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool plugged_ = true;
  int unplug_errno_ = ENODEV;
  int generation_ = 0;
  bool stalled_ = false;
  int fail_dqbuf_ = 0;
  int corrupt_ = 0;
  std::map<int, Fd> fds_;
  int next_fd_ = 100;
  int opens_ = 0, streamons_ = 0;
  std::uint64_t seq_ = 0;

  v4l2_pix_format fmt_{};
  std::uint32_t tpf_num_ = 1, tpf_den_ = 30;
  std::vector<std::shared_ptr<Buffer>> bufs_;
  int owner_ = -1;  // descriptor that allocated the buffers
  bool streaming_ = false;
  std::vector<int> queue_;  // queued buffer indices, FIFO
  std::chrono::steady_clock::time_point next_ready_{};
  std::map<void*, std::shared_ptr<Buffer>> maps_;
};

}  // namespace cuetrack
