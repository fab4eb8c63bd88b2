#include "pipeline/capture/v4l2_device.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>

namespace cuetrack {
namespace {

class SystemV4l2Device final : public V4l2Device {
 public:
  int open(const char* path, int flags) override { return ::open(path, flags | O_CLOEXEC); }
  int close(int fd) override { return ::close(fd); }
  int ioctl(int fd, unsigned long request, void* arg) override {
    int r;
    do r = ::ioctl(fd, request, arg);
    while (r == -1 && errno == EINTR);
    return r;
  }
  void* mmap(std::size_t length, int prot, int flags, int fd, off_t offset) override {
    return ::mmap(nullptr, length, prot, flags, fd, offset);
  }
  int munmap(void* addr, std::size_t length) override { return ::munmap(addr, length); }
  int poll(int fd, short events, short* revents, int timeout_ms) override {
    pollfd p{fd, events, 0};
    int r;
    do r = ::poll(&p, 1, timeout_ms);
    while (r == -1 && errno == EINTR);
    if (revents) *revents = p.revents;
    return r;
  }
};

}  // namespace

std::shared_ptr<V4l2Device> system_v4l2_device() {
  static std::shared_ptr<V4l2Device> dev = std::make_shared<SystemV4l2Device>();
  return dev;
}

}  // namespace cuetrack
