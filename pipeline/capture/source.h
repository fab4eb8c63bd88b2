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
#include <vector>

#include "core/clock.h"
#include "core/options.h"
#include "pipeline/frame.h"

namespace cuetrack {

// The kinds open_source() knows ("auto" first: it picks one from the URI), from its one registry.
std::vector<std::string> source_kinds();

// The keys source.reconnect, reconnect_initial_ms and reconnect_max_ms, their ranges and their rule, declared
// once: SourceConfig lists them, and ReconnectPolicy (reconnect.h), which a ReconnectingSource checks with them,
// so a policy built without a SourceConfig cannot wait 0 ms (a busy loop) either.
template <class V>
void visit_reconnect_keys(V& v, bool& enabled, int& initial_ms, int& max_ms) {
  v.field("reconnect", enabled,
          "live sources: re-open a lost device or stream with backoff (false: a loss ends the feed, \"failed\")");
  v.field("reconnect_initial_ms", initial_ms, closed(1, 3600000), "first wait after a loss; doubles per failed attempt");
  v.field("reconnect_max_ms", max_ms, closed(1, 3600000), "ceiling of the wait, >= `reconnect_initial_ms`");
  v.check("reconnect_max_ms", max_ms >= initial_ms ? ""
                                                   : "must be >= reconnect_initial_ms (" + std::to_string(initial_ms) +
                                                         "), got " + std::to_string(max_ms));
}

struct SourceConfig {
  std::string name;
  std::string uri;
  std::string kind = "auto";
  bool loop = false;
  int max_frames = 0;
  bool realtime = false;
  int width = 0, height = 0;
  double fps = 0;
  // V4L2 devices (docs/capture.md).
  std::string pixel_format = "auto";
  int buffers = 4;
  // Live sources (v4l2, stream): loss handling.
  bool reconnect = true;
  int reconnect_initial_ms = 500;
  int reconnect_max_ms = 10000;
  int read_timeout_ms = 5000;
  int open_timeout_ms = 10000;

  template <class V>
  void visit(V& v) {
    v.field("name", name, "name of the feed in the stream, metrics and logs (\"\": the file name of `uri`)");
    v.field("uri", uri,
            "video file, image folder, MOTChallenge sequence folder, `/dev/videoN`, `rtsp://` / `http://` URL, or "
            "`sim:bars` / `sim:<video file>` (a simulated V4L2 camera)");
    v.field("kind", kind, Choices{source_kinds()}, "what `uri` is; `auto`: from the URI");
    v.field("loop", loop,
            "restart a finite source at its end, indefinitely: frame numbers restart at 1 in a new `segment` "
            "(docs/stream.md), every target ends at the wrap and ids keep growing");
    v.field("max_frames", max_frames, at_least(0), "stop after this many frames (0 = no limit)");
    v.field("realtime", realtime, "pace a finite source at its frame rate, as a camera would deliver it");
    v.field("width", width, at_least(0), "requested capture width of a device (0 = the driver's current)");
    v.field("height", height, at_least(0), "requested capture height of a device (0 = the driver's current)");
    v.field("fps", fps, closed(0, 1000), "requested frame rate of a device (0 = the driver's current)");
    v.field("pixel_format", pixel_format, Choices{{"auto", "mjpeg", "yuyv"}},
            "V4L2: `auto` or `mjpeg` prefer MJPEG, `yuyv` prefers YUYV; the other is the fallback");
    v.field("buffers", buffers, closed(2, 32), "V4L2: mmap buffers queued in the driver");
    visit_reconnect_keys(v, reconnect, reconnect_initial_ms, reconnect_max_ms);
    v.field("read_timeout_ms", read_timeout_ms, closed(1, 3600000), "no frame for this long: the feed is lost");
    v.field("open_timeout_ms", open_timeout_ms, closed(1, 3600000),
            "bound on opening (FFmpeg connect, V4L2 first frame)");
  }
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
// A realtime source's pacing and a live source's reconnect backoff wait on
// `clock` (tests pass a fake one).
std::unique_ptr<FrameSource> open_source(const SourceConfig& cfg, const Clock& clock = steady_clock());

// The kind "auto" resolves to, for a URI.
std::string resolve_source_kind(const std::string& uri);
// The kind a source opens as: cfg.kind, or what "auto" resolves to for cfg.uri.
std::string resolve_source_kind(const SourceConfig& cfg);

// Whether the source's frames carry pixels: false only for a MOTChallenge folder without images in its
// seqinfo.ini's imDir (it yields pixel-less packets); true for every other kind, and for a folder whose
// seqinfo.ini cannot be read (opening it reports that).
bool source_has_pixels(const SourceConfig& cfg);

}  // namespace cuetrack
