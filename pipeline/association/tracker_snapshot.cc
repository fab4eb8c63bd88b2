#include "pipeline/association/tracker_snapshot.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "core/error.h"

namespace cuetrack {
namespace {

constexpr char kMagic[8] = {'C', 'T', 'S', 'N', 'A', 'P', '\r', '\n'};
constexpr std::size_t kHeader = 8 + 4 + 4 + 4;
constexpr std::uint32_t kMaxTargets = 100000, kMaxHistory = 100000, kMaxFeature = 65536, kMaxName = 4096,
                        kMaxExtra = 1u << 22;
constexpr int kMaxReserve = 1 << 24;

std::uint32_t crc32(std::string_view data) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFu;
  for (unsigned char b : data) c = table[(c ^ b) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

class Writer {
 public:
  template <class T>
  void raw(T v) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if constexpr (std::endian::native == std::endian::big) std::reverse(b, b + sizeof(T));
    out.append(reinterpret_cast<const char*>(b), sizeof(T));
  }
  void i32(int v) { raw<std::int32_t>(v); }
  void u32(std::uint32_t v) { raw(v); }
  void f64(double v) { raw(v); }
  void str(const std::string& s) {
    u32(std::uint32_t(s.size()));
    out += s;
  }
  void floats(const std::vector<float>& v) {
    u32(std::uint32_t(v.size()));
    for (float f : v) raw(f);
  }
  void doubles(const std::vector<double>& v) {
    u32(std::uint32_t(v.size()));
    for (double d : v) f64(d);
  }
  void box(const Box& b) { f64(b.x), f64(b.y), f64(b.w), f64(b.h); }
  std::string out;
};

class Reader {
 public:
  Reader(std::string_view d, const std::string& name) : d_(d), name_(name) {}
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(name_ + ": " + what + " (at byte " + std::to_string(kHeader + pos_) + ")");
  }
  template <class T>
  T raw(const char* what) {
    if (d_.size() - pos_ < sizeof(T)) fail(std::string("truncated: ") + what + " missing");
    unsigned char b[sizeof(T)];
    std::memcpy(b, d_.data() + pos_, sizeof(T));
    if constexpr (std::endian::native == std::endian::big) std::reverse(b, b + sizeof(T));
    pos_ += sizeof(T);
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
  }
  int i32(const char* what) { return raw<std::int32_t>(what); }
  // A count of items of `item_size` bytes each: at most `max`, and no more
  // than what is left, so a corrupt count cannot make us allocate.
  std::uint32_t count(const char* what, std::uint32_t max, std::size_t item_size) {
    const auto n = raw<std::uint32_t>(what);
    if (n > max) fail(std::string(what) + " " + std::to_string(n) + " is above the limit " + std::to_string(max));
    if (item_size > 0 && n > (d_.size() - pos_) / item_size)
      fail(std::string("truncated: ") + what + " " + std::to_string(n) + " does not fit in what is left");
    return n;
  }
  double f64(const char* what) {
    const double v = raw<double>(what);
    if (!std::isfinite(v)) fail(std::string(what) + " is not a finite number");
    return v;
  }
  std::string str(const char* what) {
    const std::uint32_t n = count(what, kMaxName, 1);
    std::string s(d_.substr(pos_, n));
    pos_ += n;
    return s;
  }
  std::vector<float> floats(const char* what) {
    const std::uint32_t n = count(what, kMaxFeature, 4);
    std::vector<float> v(n);
    for (auto& f : v) {
      f = raw<float>(what);
      if (!std::isfinite(f)) fail(std::string(what) + " holds a non-finite number");
    }
    return v;
  }
  std::vector<double> doubles(const char* what) {
    const std::uint32_t n = count(what, kMaxExtra, 8);
    std::vector<double> v(n);
    for (auto& d : v) d = f64(what);
    return v;
  }
  Box box(const char* what) {
    Box b;
    b.x = f64(what), b.y = f64(what), b.w = f64(what), b.h = f64(what);
    if (b.w < 0 || b.h < 0) fail(std::string(what) + " has a negative size");
    return b;
  }
  bool done() const { return pos_ == d_.size(); }

 private:
  std::string_view d_;
  const std::string& name_;
  std::size_t pos_ = 0;
};

// The fields Target and TargetSnapshot share by name (all but the history, a
// ring in one and a vector in the other, and the lifecycle's state code): one
// list that snapshot_target and restore_target both copy through, so a field
// cannot be saved and not restored.
template <class From, class To>
void copy_shared_fields(const From& a, To& b) {
  b.id = a.id;
  b.public_id = a.public_id;
  b.kalman = a.kalman;
  b.predicted = a.predicted;
  b.feature = a.feature;
  b.birth_frame = a.birth_frame, b.last_seen_frame = a.last_seen_frame, b.hits = a.hits, b.hit_streak = a.hit_streak;
  b.time_since_update = a.time_since_update, b.age = a.age;
  b.first_tracked_frame = a.first_tracked_frame, b.last_tracked_frame = a.last_tracked_frame;
  b.tracked_frames = a.tracked_frames;
  b.score = a.score;
}

}  // namespace

TargetSnapshot snapshot_target(const Target& t, int state) {
  TargetSnapshot s;
  copy_shared_fields(t, s);
  s.state = state;
  s.history.reserve(t.history.size());
  for (std::size_t i = 0; i < t.history.size(); ++i) s.history.push_back(t.history[i]);
  return s;
}

void restore_target(const TargetSnapshot& s, Target& t) {
  copy_shared_fields(s, t);
  t.history.clear();
  for (const TargetObservation& o : s.history) t.history.push() = o;  // the ring keeps the newest
}

std::string encode_snapshot(const TrackerSnapshot& s) {
  Writer w;
  w.str(s.source);
  w.str(s.lifecycle);
  w.str(s.config);
  w.raw<std::int64_t>(s.saved_unix_ms);
  w.u32(s.final ? 1u : 0u);
  w.i32(s.next_id);
  w.i32(s.next_public_id);
  w.i32(s.id_reserve);
  w.i32(s.last_frame);
  w.raw<std::int64_t>(s.frames_seen);
  w.doubles(s.extra);
  w.u32(std::uint32_t(s.targets.size()));
  for (const TargetSnapshot& t : s.targets) {
    w.i32(t.id);
    w.i32(t.public_id);
    w.i32(t.state);
    for (int v : {t.birth_frame, t.last_seen_frame, t.hits, t.hit_streak, t.time_since_update, t.age,
                  t.first_tracked_frame, t.last_tracked_frame, t.tracked_frames})
      w.i32(v);
    w.f64(t.score);
    for (int i = 0; i < 8; ++i) w.f64(t.kalman.mean(i));
    for (int i = 0; i < 64; ++i) w.f64(t.kalman.cov(i / 8, i % 8));
    w.box(t.predicted);
    w.floats(t.feature);
    w.doubles(t.extra);
    w.u32(std::uint32_t(t.history.size()));
    for (const TargetObservation& o : t.history) {
      w.i32(o.frame);
      w.box(o.box);
      w.f64(o.score);
      w.floats(o.feature);
    }
  }
  Writer h;
  h.out.append(kMagic, sizeof kMagic);
  h.u32(kSnapshotVersion);
  h.u32(std::uint32_t(w.out.size()));
  h.u32(crc32(w.out));
  return h.out + w.out;
}

TrackerSnapshot decode_snapshot(std::string_view bytes, const std::string& name) {
  if (bytes.size() < kHeader) {
    if (bytes.size() < sizeof kMagic || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
      throw InputError(name + ": not a cuetrack tracker snapshot (no CTSNAP header; " + std::to_string(bytes.size()) +
                       " bytes)");
    throw InputError(name + ": truncated: " + std::to_string(bytes.size()) + " bytes, shorter than the header");
  }
  if (std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw InputError(name + ": not a cuetrack tracker snapshot (no CTSNAP header)");
  Reader h(bytes.substr(8, 12), name);
  const auto version = h.raw<std::uint32_t>("version");
  const auto size = h.raw<std::uint32_t>("payload size");
  const auto crc = h.raw<std::uint32_t>("checksum");
  if (version != kSnapshotVersion)
    throw InputError(name + ": snapshot version " + std::to_string(version) + ", this build reads version " +
                     std::to_string(kSnapshotVersion));
  const std::string_view payload = bytes.substr(kHeader);
  if (payload.size() != size)
    throw InputError(name + ": " + (payload.size() < size ? "truncated" : "trailing bytes") + ": the header says " +
                     std::to_string(size) + " payload bytes, the file has " + std::to_string(payload.size()));
  if (crc32(payload) != crc) throw InputError(name + ": checksum mismatch (the file is corrupt)");

  Reader r(payload, name);
  TrackerSnapshot s;
  s.source = r.str("source name");
  s.lifecycle = r.str("lifecycle");
  if (s.lifecycle != "baseline" && s.lifecycle != "mdp") r.fail("unknown lifecycle '" + s.lifecycle + "'");
  s.config = r.str("config");
  s.saved_unix_ms = r.raw<std::int64_t>("save time");
  const auto flags = r.raw<std::uint32_t>("flags");
  if (flags > 1) r.fail("unknown flags " + std::to_string(flags));
  s.final = flags & 1;
  s.next_id = r.i32("next id");
  s.next_public_id = r.i32("next public id");
  s.id_reserve = r.i32("id reserve");
  s.last_frame = r.i32("last frame");
  s.frames_seen = r.raw<std::int64_t>("frames seen");
  if (s.next_id < 1) r.fail("next id " + std::to_string(s.next_id) + " is not >= 1");
  if (s.next_public_id < 1) r.fail("next public id " + std::to_string(s.next_public_id) + " is not >= 1");
  if (s.id_reserve < 0 || s.id_reserve > kMaxReserve)
    r.fail("id reserve " + std::to_string(s.id_reserve) + " is not in 0.." + std::to_string(kMaxReserve));
  if (s.last_frame < 0) r.fail("last frame " + std::to_string(s.last_frame) + " is negative");
  if (s.frames_seen < 0) r.fail("frames seen " + std::to_string(s.frames_seen) + " is negative");
  s.extra = r.doubles("tracker extra");
  // A target takes at least 3 + 9 + 1 + 72 + 4 words and three counts.
  const std::uint32_t n = r.count("target count", kMaxTargets, 12 * 4 + 77 * 8 + 12);
  std::set<int> ids, public_ids;
  s.targets.resize(n);
  for (TargetSnapshot& t : s.targets) {
    t.id = r.i32("target id");
    if (t.id < 1 || t.id >= s.next_id)
      r.fail("target id " + std::to_string(t.id) + " is not in 1.." + std::to_string(s.next_id - 1));
    if (!ids.insert(t.id).second) r.fail("target id " + std::to_string(t.id) + " occurs twice");
    t.public_id = r.i32("public id");
    if (t.public_id < 0 || t.public_id >= s.next_public_id)
      r.fail("public id " + std::to_string(t.public_id) + " is not in 0.." + std::to_string(s.next_public_id - 1));
    if (t.public_id > 0 && !public_ids.insert(t.public_id).second)
      r.fail("public id " + std::to_string(t.public_id) + " occurs twice");
    t.state = r.i32("target state");
    if (t.state < 0 || t.state > 15) r.fail("target state " + std::to_string(t.state) + " is out of range");
    for (int* v : {&t.birth_frame, &t.last_seen_frame, &t.hits, &t.hit_streak, &t.time_since_update, &t.age,
                   &t.first_tracked_frame, &t.last_tracked_frame, &t.tracked_frames}) {
      *v = r.i32("target counter");
      if (*v < 0) r.fail("target " + std::to_string(t.id) + ": a counter is negative");
    }
    if (t.last_seen_frame > s.last_frame || t.last_tracked_frame > s.last_frame || t.birth_frame > s.last_frame)
      r.fail("target " + std::to_string(t.id) + ": a frame after the last frame " + std::to_string(s.last_frame));
    t.score = r.f64("target score");
    for (int i = 0; i < 8; ++i) t.kalman.mean(i) = r.f64("Kalman mean");
    for (int i = 0; i < 64; ++i) t.kalman.cov(i / 8, i % 8) = r.f64("Kalman covariance");
    if (!(t.kalman.mean(3) > 0)) r.fail("target " + std::to_string(t.id) + ": Kalman height is not positive");
    t.predicted = r.box("predicted box");
    t.feature = r.floats("target feature");
    t.extra = r.doubles("target extra");
    const std::uint32_t m = r.count("history length", kMaxHistory, 4 + 5 * 8 + 4);
    t.history.resize(m);
    int prev = -1;
    for (TargetObservation& o : t.history) {
      o.frame = r.i32("observation frame");
      if (o.frame <= prev || o.frame > s.last_frame)
        r.fail("target " + std::to_string(t.id) + ": observation frames must increase up to the last frame");
      prev = o.frame;
      o.box = r.box("observation box");
      o.score = r.f64("observation score");
      o.feature = r.floats("observation feature");
    }
  }
  if (!r.done()) r.fail("trailing bytes after the last target");
  return s;
}

void write_snapshot_file(const std::string& path, const TrackerSnapshot& s) { write_snapshot_bytes(path, encode_snapshot(s)); }

void write_snapshot_bytes(const std::string& path, const std::string& bytes) {
  const std::string tmp = path + ".tmp";
  auto fail = [&](const std::string& what, const std::string& p) {
    throw InputError(p + ": " + what + ": " + std::strerror(errno));
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
  if (fd < 0) fail("cannot create", tmp);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int e = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      errno = e;
      fail("write failed (disk full?)", tmp);
    }
    done += std::size_t(n);
  }
  if (::fsync(fd) != 0) {
    const int e = errno;
    ::close(fd);
    errno = e;
    fail("fsync failed", tmp);
  }
  ::close(fd);
  if (::rename(tmp.c_str(), path.c_str()) != 0) fail("cannot rename over", path);
  std::string dir = std::filesystem::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0) fail("cannot open the directory to sync it", dir);
  const int rc = ::fsync(dfd);
  ::close(dfd);
  if (rc != 0) fail("fsync failed", dir);
}

TrackerSnapshot read_snapshot_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": no such file (or not readable)");
  std::ostringstream ss;
  ss << in.rdbuf();
  return decode_snapshot(ss.str(), path);
}

}  // namespace cuetrack
