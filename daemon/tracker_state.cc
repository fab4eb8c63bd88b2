#include "daemon/tracker_state.h"

#include <algorithm>
#include <time.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <utility>

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include "core/error.h"

namespace cuetrack {
namespace fs = std::filesystem;

namespace {

// This thread's CPU time: what a snapshot costs, whatever else the machine runs.
double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) / 1e6;
}

// Hands every update to the real tracker, then lets the writer take its
// snapshot; a finish() while the feed is stopping is a drain: the final
// snapshot first, then the targets end.
class SnapshottingTracker final : public Tracker {
 public:
  SnapshottingTracker(std::unique_ptr<Tracker> inner, std::unique_ptr<SnapshotWriter> writer,
                      const std::atomic<bool>& stop)
      : inner_(std::move(inner)), writer_(std::move(writer)), stop_(stop) {}
  void update(FramePacket& p) override {
    inner_->update(p);
    writer_->after_update(*inner_);  // inside update(): the runner times it with the tracker stage
  }
  void finish(FramePacket& last) override {
    if (stop_.load()) writer_->write_final(*inner_);
    inner_->finish(last);
  }
  TrackerSnapshot snapshot() const override { return inner_->snapshot(); }
  void restore(const TrackerSnapshot& s) override { inner_->restore(s); }
  void set_clock(const Clock& c) override {
    Tracker::set_clock(c);
    inner_->set_clock(c);
  }

 private:
  std::unique_ptr<Tracker> inner_;
  std::unique_ptr<SnapshotWriter> writer_;
  const std::atomic<bool>& stop_;
};

// A restored feed's frame numbers go on after the snapshot's last frame, so
// the tracker sees them increase (the restart gap counts as one frame).
class FrameOffsetSource final : public WrappedSource {
 public:
  FrameOffsetSource(std::unique_ptr<FrameSource> inner, int offset)
      : WrappedSource(std::move(inner)), offset_(offset) {}
  bool read(FramePacket& p) override {
    if (!inner_->read(p)) return false;
    p.frame += offset_;
    return true;
  }

 private:
  int offset_;
};

// Features of another size than the extractor's would fail the first
// match (blend_feature): such a snapshot restores ids only.
std::string feature_size_fault(const TrackerSnapshot& s, std::size_t dim) {
  for (const TargetSnapshot& t : s.targets) {
    bool ok = t.feature.empty() || t.feature.size() == dim;
    for (const TargetObservation& o : t.history) ok = ok && (o.feature.empty() || o.feature.size() == dim);
    if (!ok) return "inconsistent: target " + std::to_string(t.id) + " has features of another size than " + std::to_string(dim);
  }
  return "";
}

}  // namespace

std::string resolve_state_dir(const std::string& flag, const StateConfig& cfg, std::string* why) {
  auto say = [&](const std::string& w) {
    if (why) *why = w;
  };
  if (!flag.empty()) {
    say("--state-dir");
    return flag;
  }
  if (cfg.dir == "none") {
    say("state.dir: none");
    return "";
  }
  if (!cfg.dir.empty()) {
    say("state.dir");
    return cfg.dir;
  }
  if (const char* env = std::getenv("STATE_DIRECTORY"); env && *env) {
    say("$STATE_DIRECTORY");
    const std::string all = env;
    return all.substr(0, all.find(':'));  // systemd lists one entry per StateDirectory= path
  }
  say("no --state-dir, state.dir or $STATE_DIRECTORY");
  return "";
}

std::string snapshot_path(const std::string& dir, const std::string& feed) {
  std::string name;
  bool changed = feed.empty();
  for (char c : feed) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                    c == '_' || c == '-';
    name += ok ? c : '_';
    changed |= !ok;
  }
  if (name.empty() || name[0] == '.') name = "_" + name;
  if (changed) {
    std::uint32_t h = 2166136261u;  // FNV-1a
    for (unsigned char c : feed) h = (h ^ c) * 16777619u;
    char buf[16];
    std::snprintf(buf, sizeof buf, "-%08x", h);
    name += buf;
  }
  return (fs::path(dir) / (name + ".snapshot")).string();
}

std::string state_fingerprint(const FeedConfig& c, std::size_t feature_dim) {
  std::string s = "lifecycle=" + c.tracker.lifecycle + " similarity=" + c.tracker.similarity;
  if (c.tracker.similarity == "learned") s += ":" + learned_model_path(c.tracker);
  s += " features=" + c.features.kind;
  if (c.features.kind == "cnn") s += ":" + c.features.model;
  s += " dim=" + std::to_string(feature_dim);
  if (c.tracker.lifecycle == "mdp") s += " family=" + c.detector.family;
  return s;
}

SnapshotWriter::SnapshotWriter(std::string path, std::string source, std::string fingerprint, double interval_s,
                               const Clock& clock)
    : path_(std::move(path)),
      source_(std::move(source)),
      fingerprint_(std::move(fingerprint)),
      interval_s_(interval_s),
      clock_(clock),
      next_(clock.now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(interval_s))) {
  thread_ = std::thread([this] { loop(); });
}

SnapshotWriter::~SnapshotWriter() {
  {
    std::lock_guard lk(mu_);
    closing_ = true;
  }
  cv_.notify_all();
  thread_.join();
  const std::uint64_t n = written_.load();
  if (n > 0)
    spdlog::info("feed '{}': {} snapshot(s) written to {}, {} bytes the last; the track stage's copy mean {:.3f} ms, max "
                 "{:.3f} ms; the writer's encode and atomic write mean {:.2f} ms, max {:.2f} ms (CPU time)",
                 source_, n, path_, last_bytes_, taken_ ? copy_ms_sum_ / double(taken_) : 0.0, copy_ms_max_,
                 write_ms_sum_ / double(n), write_ms_max_);
}

TrackerSnapshot SnapshotWriter::take(const Tracker& t, bool final) {
  TrackerSnapshot s = t.snapshot();
  s.source = source_;
  s.config = fingerprint_;
  s.saved_unix_ms = clock_.unix_ms();
  s.final = final;
  // The reserve: three times the most public ids given in one interval, at least 16.
  if (last_public_ > 0) max_issued_ = std::max(max_issued_, s.next_public_id - last_public_);
  last_public_ = s.next_public_id;
  s.id_reserve = std::max(16, 3 * max_issued_);
  return s;
}

bool SnapshotWriter::after_update(const Tracker& t) {
  const auto now = clock_.now();
  if (now < next_) return false;
  const double cpu0 = thread_cpu_ms();
  next_ = now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(interval_s_));
  TrackerSnapshot s = take(t, false);
  {
    std::lock_guard lk(mu_);
    pending_ = std::move(s);  // a snapshot the writer has not reached yet is replaced
  }
  cv_.notify_one();
  const double cpu = thread_cpu_ms() - cpu0;
  ++taken_;
  copy_ms_sum_ += cpu;
  copy_ms_max_ = std::max(copy_ms_max_, cpu);
  return true;
}

void SnapshotWriter::write_final(const Tracker& t) {
  TrackerSnapshot s = take(t, true);
  {
    std::lock_guard lk(mu_);
    pending_.reset();
  }
  write(s, true);
}

void SnapshotWriter::write(const TrackerSnapshot& s, bool final) {
  std::lock_guard lk(write_mu_);
  // A periodic snapshot the writer took before the final one must not replace it.
  if (!final && wrote_final_) return;
  try {
    const double cpu0 = thread_cpu_ms();
    const std::string bytes = encode_snapshot(s);
    write_snapshot_bytes(path_, bytes);
    const double ms = thread_cpu_ms() - cpu0;
    write_ms_sum_ += ms;
    write_ms_max_ = std::max(write_ms_max_, ms);
    last_bytes_ = bytes.size();
    ++written_;
    wrote_final_ = wrote_final_ || final;
    if (failing_) spdlog::info("feed '{}': snapshots are written again to {}", source_, path_);
    failing_ = false;
  } catch (const InputError& e) {
    ++failures_;
    if (!failing_) spdlog::error("feed '{}': cannot write its snapshot: {}", source_, e.what());
    failing_ = true;
  }
}

void SnapshotWriter::loop() {
  std::unique_lock lk(mu_);
  while (true) {
    cv_.wait(lk, [&] { return pending_.has_value() || closing_; });
    if (!pending_) return;  // closing, nothing left
    TrackerSnapshot s = std::move(*pending_);
    pending_.reset();
    lk.unlock();
    write(s, false);
    lk.lock();
  }
}

void prepare_feed_state(PipelineStages& st, const FeedConfig& cfg, const std::string& state_dir,
                        const StateConfig& state, const std::atomic<bool>& stop, const Clock& clock) {
  if (state_dir.empty() || !st.source->live()) return;  // a finite source replays from its first frame
  const std::string& name = st.name;
  std::error_code ec;
  fs::create_directories(state_dir, ec);
  if (ec) {
    spdlog::error("feed '{}': no snapshots: cannot create the state directory {}: {}", name, state_dir, ec.message());
    return;
  }
  const std::string path = snapshot_path(state_dir, name);
  const std::size_t dim = st.features ? st.features->dimension() : 0;
  const std::string fingerprint = state_fingerprint(cfg, dim);
  int offset = 0;
  if (fs::exists(path, ec)) {
    std::optional<TrackerSnapshot> s;
    try {
      s = read_snapshot_file(path);
      if (s->source != name)
        throw InputError(path + ": a snapshot of feed '" + s->source + "', not of '" + name + "'");
    } catch (const InputError& e) {
      s.reset();
      fs::rename(path, path + ".refused", ec);
      spdlog::warn("feed '{}': snapshot refused, starting fresh: {} (kept as {}.refused)", name, e.what(), path);
    }
    if (s) {
      const double age_s = double(clock.unix_ms() - s->saved_unix_ms) / 1000.0;
      std::string why;
      if (age_s > state.max_age_s) why = fmt::format("too old ({:.1f} s, state.max_age_s {})", age_s, state.max_age_s);
      else if (age_s < -1.0) why = fmt::format("from the future ({:.1f} s ahead: the clock changed?)", -age_s);
      else if (s->config != fingerprint) why = "of another configuration (" + s->config + "; now " + fingerprint + ")";
      else if (const std::string f = feature_size_fault(*s, dim); !f.empty()) why = f;
      if (why.empty()) {
        try {
          st.tracker->restore(*s);
          offset = s->last_frame;
          spdlog::info("feed '{}': restored {} target(s) from {} ({:.1f} s old{}); frames go on after {}, new ids from {}",
                       name, s->targets.size(), path, age_s, s->final ? "" : ", periodic", s->last_frame,
                       s->final ? s->next_public_id : s->next_public_id + s->id_reserve);
        } catch (const InputError& e) {
          why = std::string("not restorable: ") + e.what();
        }
      }
      if (!why.empty()) {
        TrackerSnapshot ids;
        ids.source = s->source;
        ids.lifecycle = s->lifecycle;
        ids.next_id = s->next_id;
        ids.next_public_id = s->next_public_id;
        ids.id_reserve = s->id_reserve;
        ids.final = s->final;
        st.tracker->restore(ids);  // no targets, no clock: cannot fail
        spdlog::info("feed '{}': snapshot {} {}: its targets start fresh, new ids from {}", name, path, why,
                     s->final ? s->next_public_id : s->next_public_id + s->id_reserve);
      }
    }
  }
  if (offset > 0) st.source = std::make_unique<FrameOffsetSource>(std::move(st.source), offset);
  st.tracker = std::make_unique<SnapshottingTracker>(
      std::move(st.tracker), std::make_unique<SnapshotWriter>(path, name, fingerprint, state.interval_s, clock), stop);
  spdlog::info("feed '{}': snapshots every {} s to {}", name, state.interval_s, path);
}

}  // namespace cuetrack
