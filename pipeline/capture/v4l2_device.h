// The system calls V4L2 capture needs, behind an interface so the capture
// code runs unchanged against a real /dev/videoN or a simulated driver
// (v4l2_sim.h). Every call follows the syscall convention: -1 (MAP_FAILED
// for mmap) with errno set on failure.
#pragma once

#include <sys/types.h>

#include <cstddef>
#include <memory>

namespace cuetrack {

class V4l2Device {
 public:
  virtual ~V4l2Device() = default;
  virtual int open(const char* path, int flags) = 0;
  virtual int close(int fd) = 0;
  // `request` is a VIDIOC_* code, `arg` the matching v4l2_* struct.
  virtual int ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual void* mmap(std::size_t length, int prot, int flags, int fd, off_t offset) = 0;
  virtual int munmap(void* addr, std::size_t length) = 0;
  // Waits for `events` on one descriptor; returns 1 with *revents filled, 0
  // on timeout, -1 on error.
  virtual int poll(int fd, short events, short* revents, int timeout_ms) = 0;
};

// The kernel: ::open, ::ioctl, ... (ioctl and poll retried on EINTR).
std::shared_ptr<V4l2Device> system_v4l2_device();

}  // namespace cuetrack
