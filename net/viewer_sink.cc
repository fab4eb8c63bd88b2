#include "net/viewer_sink.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "net/messages.h"

namespace cuetrack {
namespace {

// One decimal is plenty for pixel positions on a viewer.
void append_1dp(std::string& out, double v) {
  char buf[32];
  int n = std::snprintf(buf, sizeof buf, "%.1f", std::isfinite(v) ? v : 0.0);
  out.append(buf, std::size_t(std::max(n, 0)));
}

}  // namespace

ViewerSink::ViewerSink(std::string name, int index, int viewer_fps, int trail, const Clock& clock,
                       JpegEncoder* encoder, std::shared_ptr<const std::atomic<int>> every_feed_viewers)
    : name_(std::move(name)),
      index_(index),
      fps_(viewer_fps),
      trail_(trail),
      clock_(clock),
      encoder_(encoder),
      every_feed_(std::move(every_feed_viewers)),
      watchers_(std::make_shared<std::atomic<int>>(0)) {}

bool ViewerSink::watched() const {
  return (every_feed_ && every_feed_->load(std::memory_order_relaxed) > 0) ||
         watchers_->load(std::memory_order_relaxed) > 0;
}

double ViewerSink::hz() const {
  const std::size_t n = std::min(n_times_, times_.size());
  if (n < 2) return 0;
  const auto newest = times_[(n_times_ - 1) % times_.size()];
  const auto oldest = times_[(n_times_ - n) % times_.size()];
  const double span = std::chrono::duration<double>(newest - oldest).count();
  return span > 0 ? double(n - 1) / span : 0;
}

void ViewerSink::update_trails(const FramePacket& p) {
  const int len = trail_;
  if (len <= 0) return;
  if (p.frame < last_frame_) trails_.clear();  // the source restarted (loop)
  for (const TrackOutput& t : p.tracks) {
    if (t.id <= 0) continue;  // tentative: no identity to draw a trail for
    Trail& tr = trails_[t.id];
    tr.points.emplace_back(float(t.box.cx()), float(t.box.bottom()));
    while (tr.points.size() > std::size_t(len)) tr.points.pop_front();
    tr.last_frame = p.frame;
  }
  for (const TrackEnd& e : p.ended) trails_.erase(e.id);
  std::erase_if(trails_, [&](const auto& kv) { return kv.second.last_frame < p.frame - len; });
}

std::string ViewerSink::frame_json(const FramePacket& p) const {
  std::string j = encode_frame_message(p);
  j.pop_back();  // the closing brace: append the viewer's members
  j += ",\"width\":" + std::to_string(p.width) + ",\"height\":" + std::to_string(p.height) + ",\"hz\":";
  append_1dp(j, hz());
  j += ",\"trails\":{";
  bool first = true;
  for (const auto& [id, tr] : trails_) {
    if (tr.last_frame != p.frame) continue;  // only ids present in this frame
    if (!first) j += ',';
    first = false;
    j += '"' + std::to_string(id) + "\":[";
    for (std::size_t i = 0; i < tr.points.size(); ++i) {
      if (i) j += ',';
      j += '[';
      append_1dp(j, tr.points[i].first);
      j += ',';
      append_1dp(j, tr.points[i].second);
      j += ']';
    }
    j += ']';
  }
  j += "}}";
  return j;
}

void ViewerSink::consume(const FramePacket& p) {
  const auto now = clock_.now();
  times_[n_times_++ % times_.size()] = now;
  if (!encoder_ || !watched()) {
    trails_.clear();
    last_frame_ = p.frame;
    return;
  }
  update_trails(p);
  last_frame_ = p.frame;
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / fps_));
  if (last_handoff_ != Clock::time_point{} && now - last_handoff_ < period) return;
  last_handoff_ = now;

  ViewerFrame f;
  f.json = frame_json(p);
  if (p.has_pixels()) f.image = p.image.clone();  // the pipeline may reuse its buffer
  encoder_->put_frame(index_, std::move(f));
}

void ViewerSink::finish(const std::string& source, int, int frames, const std::vector<TrackEnd>&) {
  if (!encoder_) return;
  trails_.clear();
  encoder_->put_end(index_, encode_end_of_stream(source.empty() ? name_ : source, frames));
}

}  // namespace cuetrack
