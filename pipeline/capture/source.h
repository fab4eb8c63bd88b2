// Capture stage: where frames come from.
//
//   video file | image folder | MOTChallenge folder | V4L2 device | RTSP/HTTP URL
//        \__________________________ FrameSource::read() ______________/
//                                         |
//                                    FramePacket (frame number, timestamps, BGR image)
//
// Frame numbers are 1-based as in MOTChallenge files: video frame k-1 is
// frame k (PETS09-S2L1's det.txt against vtest.avi relies on this). A
// MOTChallenge folder without images yields pixel-less packets of the size
// in its seqinfo.ini, so trackers can run on detections alone.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "pipeline/frame.h"

namespace cuetrack {

struct SourceConfig {
  std::string name;            // shown in the stream; defaults to the input's file name
  std::string uri;             // path, device (/dev/video0), rtsp:// / http:// URL, or sim:bars | sim:<video>
  std::string kind = "auto";   // auto | video | images | mot | v4l2 | stream
  bool loop = false;           // restart a finite source at its end (daemon demos)
  int max_frames = 0;          // stop after this many frames (0 = no limit)
  bool realtime = false;       // pace a finite source at its frame rate, as a camera would deliver it
  int width = 0, height = 0;   // requested capture size for devices (0 = driver default)
  double fps = 0;              // requested device rate (0 = driver default)
  // V4L2 devices (docs/capture.md).
  std::string pixel_format = "auto";  // auto | mjpeg | yuyv: preferred, the other one is the fallback
  int buffers = 4;                    // mmap buffers queued in the driver (2..32)
  // Live sources (v4l2, stream): loss handling.
  bool reconnect = true;              // re-open a lost feed with backoff; false: a loss ends the feed
  int reconnect_initial_ms = 500;     // first wait after a loss; doubles per failed attempt
  int reconnect_max_ms = 10000;       // ceiling of the wait
  int read_timeout_ms = 5000;         // no frame for this long = the feed is lost
  int open_timeout_ms = 10000;        // bound on opening (FFmpeg connect, V4L2 first frame)

  bool operator==(const SourceConfig&) const = default;
};

// Throws InputError naming source.<key> for out-of-range values.
void validate(const SourceConfig& cfg);

// What a source reports about its connection, for metrics and the stream.
struct SourceHealth {
  std::string state = "streaming";  // streaming | reconnecting | ended | failed
  std::uint64_t reconnects = 0;     // successful re-opens after a loss
  std::uint64_t failures = 0;       // losses (read or open failures)
  std::string last_error;           // why the last loss happened ("" if none)
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // Fills frame, timestamps, image, width and height. Returns false at the end.
  virtual bool read(FramePacket& p) = 0;
  // Live sources (cameras, network streams) produce frames whether or not
  // the pipeline keeps up; the runner drops their oldest frames when behind.
  virtual bool live() const = 0;
  // Nominal frame rate, 0 when unknown.
  virtual double fps() const = 0;
  // Number of frames when known in advance, else -1.
  virtual int length() const { return -1; }
  // MOTChallenge folder the source came from, when any ("" otherwise): lets
  // callers find its det/det.txt.
  virtual std::string sequence_dir() const { return {}; }
  virtual std::string describe() const = 0;
  // Thread-safe: read from the metrics thread while another thread reads frames.
  virtual SourceHealth health() const { return {}; }
  // Thread-safe: asks a read() blocked on a live feed (or waiting to
  // reconnect) to return false soon; later reads return false too. The live
  // reader thread's owner calls it before joining that thread.
  virtual void interrupt() {}
};

// A source that wraps another and forwards to it everything it does not
// override itself.
class WrappedSource : public FrameSource {
 public:
  explicit WrappedSource(std::unique_ptr<FrameSource> inner) : inner_(std::move(inner)) {}
  bool read(FramePacket& p) override { return inner_->read(p); }
  bool live() const override { return inner_->live(); }
  double fps() const override { return inner_->fps(); }
  int length() const override { return inner_->length(); }
  std::string sequence_dir() const override { return inner_->sequence_dir(); }
  std::string describe() const override { return inner_->describe(); }
  SourceHealth health() const override { return inner_->health(); }
  void interrupt() override { inner_->interrupt(); }

 protected:
  std::unique_ptr<FrameSource> inner_;
};

// Resolves `kind` ("auto" looks at the URI) and opens the source.
// Throws InputError naming the path and reason when it cannot be opened.
std::unique_ptr<FrameSource> open_source(const SourceConfig& cfg);

// The kind "auto" resolves to, for a URI.
std::string resolve_source_kind(const std::string& uri);

}  // namespace cuetrack
