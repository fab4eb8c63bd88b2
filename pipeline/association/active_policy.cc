#include "pipeline/association/active_policy.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/box.h"
#include "core/error.h"

namespace cuetrack {

const std::array<const char*, ActivePolicy::kFeatureCount> ActivePolicy::kFeatureNames = {
    "quantile", "score", "log_height", "log_aspect", "bottom", "overlap_frame", "overlap_higher", "support_prev"};

namespace {

constexpr const char* kFormat = "cuetrack active policy 1";

[[noreturn]] void bad(const std::string& path, const std::string& key, const std::string& what) {
  throw InputError(path + ": key '" + key + "': " + what);
}

const nlohmann::json& need(const nlohmann::json& j, const std::string& path, const std::string& key) {
  auto it = j.find(key);
  if (it == j.end()) bad(path, key, "missing");
  return *it;
}

double finite_number(const nlohmann::json& v, const std::string& path, const std::string& key) {
  if (!v.is_number()) bad(path, key, "must be a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) bad(path, key, "must be finite");
  return d;
}

std::vector<double> numbers(const nlohmann::json& j, const std::string& path, const std::string& key, std::size_t n) {
  const nlohmann::json& v = need(j, path, key);
  if (!v.is_array()) bad(path, key, "must be a list of numbers");
  if (v.size() != n)
    bad(path, key, std::to_string(v.size()) + " values, 'features' has " + std::to_string(n));
  std::vector<double> out;
  for (std::size_t i = 0; i < v.size(); ++i) out.push_back(finite_number(v[i], path, key + "[" + std::to_string(i) + "]"));
  return out;
}

bool usable(const Detection& d) {
  return std::isfinite(d.score) && std::isfinite(d.box.x) && std::isfinite(d.box.y) && d.box.w > 0 && d.box.h > 0 &&
         std::isfinite(d.box.w) && std::isfinite(d.box.h);
}

}  // namespace

ActivePolicy ActivePolicy::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the Active policy file");
  std::stringstream ss;
  ss << in.rdbuf();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ss.str());
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw InputError(path + ": not an Active policy (a JSON object is expected)");
  const nlohmann::json& fmt = need(j, path, "format");
  if (!fmt.is_string() || fmt.get<std::string>() != kFormat)
    bad(path, "format", std::string("must be \"") + kFormat + "\"");
  ActivePolicy p;
  p.path_ = path;
  const nlohmann::json& fam = need(j, path, "family");
  if (!fam.is_string() || fam.get<std::string>().empty()) bad(path, "family", "must be a non-empty string");
  p.family_ = fam.get<std::string>();
  const nlohmann::json& feats = need(j, path, "features");
  if (!feats.is_array() || feats.empty()) bad(path, "features", "must be a non-empty list of feature names");
  for (std::size_t k = 0; k < feats.size(); ++k) {
    const std::string key = "features[" + std::to_string(k) + "]";
    if (!feats[k].is_string()) bad(path, key, "must be a feature name");
    const std::string name = feats[k].get<std::string>();
    auto it = std::find_if(kFeatureNames.begin(), kFeatureNames.end(), [&](const char* n) { return name == n; });
    if (it == kFeatureNames.end()) {
      std::string known;
      for (const char* n : kFeatureNames) known += std::string(known.empty() ? "" : ", ") + n;
      bad(path, key, "unknown feature '" + name + "' (known: " + known + ")");
    }
    const std::size_t idx = std::size_t(it - kFeatureNames.begin());
    if (std::find(p.index_.begin(), p.index_.end(), idx) != p.index_.end()) bad(path, key, "'" + name + "' given twice");
    p.names_.push_back(name);
    p.index_.push_back(idx);
  }
  const std::size_t n = p.names_.size();
  p.mean_ = numbers(j, path, "mean", n);
  p.scale_ = numbers(j, path, "scale", n);
  p.weights_ = numbers(j, path, "weights", n);
  for (std::size_t k = 0; k < n; ++k)
    if (!(p.scale_[k] > 0)) bad(path, "scale[" + std::to_string(k) + "]", "must be > 0");
  p.bias_ = finite_number(need(j, path, "bias"), path, "bias");
  p.threshold_ = finite_number(need(j, path, "threshold"), path, "threshold");
  if (p.threshold_ < 0 || p.threshold_ > 1) bad(path, "threshold", "must be in [0, 1]");
  const nlohmann::json& win = need(j, path, "quantile_window");
  if (!win.is_number_integer() || win.get<long long>() < 1 || win.get<long long>() > 1000000)
    bad(path, "quantile_window", "must be an integer in [1, 1000000]");
  p.window_ = std::size_t(win.get<long long>());
  p.ring_.reserve(p.window_);
  p.sorted_.reserve(p.window_);
  return p;
}

double ActivePolicy::probability(const Features& f) const {
  double z = bias_;
  for (std::size_t k = 0; k < index_.size(); ++k) z += weights_[k] * (f[index_[k]] - mean_[k]) / scale_[k];
  return 1.0 / (1.0 + std::exp(-z));
}

void ActivePolicy::reset() {
  ring_.clear();
  sorted_.clear();
  head_ = 0;
  prev_.clear();
  prev_frame_ = -1;
}

double ActivePolicy::quantile(double s) const {
  if (sorted_.empty()) return 0.5;
  const auto lo = std::lower_bound(sorted_.begin(), sorted_.end(), s);
  const auto hi = std::upper_bound(lo, sorted_.end(), s);
  return (double(lo - sorted_.begin()) + 0.5 * double(hi - lo)) / double(sorted_.size());
}

// Layout: head, previous frame, window size n, n scores (ring order), box count m, 4 m box values.
void ActivePolicy::save_state(std::vector<double>& out) const {
  out.insert(out.end(), {double(head_), double(prev_frame_), double(ring_.size())});
  out.insert(out.end(), ring_.begin(), ring_.end());
  out.push_back(double(prev_.size()));
  for (const Box& b : prev_) out.insert(out.end(), {b.x, b.y, b.w, b.h});
}

void ActivePolicy::restore_state(const double* d, std::size_t n) {
  auto bad = [&](const std::string& what) { throw InputError(path_ + ": restored Active policy state: " + what); };
  std::size_t pos = 0;
  auto count = [&](double hi) {
    if (pos >= n) bad("truncated");
    const double v = d[pos++];
    if (!(v >= 0 && v <= hi) || v != std::floor(v)) bad("a count is out of range");
    return std::size_t(v);
  };
  if (n < 3) bad("truncated");
  const std::size_t head = count(double(window_));
  if (!(d[pos] >= -1 && d[pos] <= 2e9) || d[pos] != std::floor(d[pos])) bad("bad previous frame");
  const int prev_frame = int(d[pos++]);
  const std::size_t m = count(double(window_));
  if (n - pos < m || (m < window_ && head != 0) || (m == window_ && head >= window_)) bad("bad score window");
  std::vector<double> ring(d + pos, d + pos + m);
  pos += m;
  const std::size_t boxes = count(1e6);
  if ((n - pos) / 4 < boxes || n - pos != 4 * boxes) bad("bad box list");
  std::vector<Box> prev(boxes);
  for (Box& b : prev) b = Box{d[pos], d[pos + 1], d[pos + 2], d[pos + 3]}, pos += 4;
  ring_ = std::move(ring);
  head_ = head;
  sorted_ = ring_;
  std::sort(sorted_.begin(), sorted_.end());
  prev_ = std::move(prev);
  prev_frame_ = prev_frame;
}

void ActivePolicy::begin_frame(const std::vector<Detection>& dets, int height, int frame) {
  const std::size_t n = dets.size();
  if (frame != prev_frame_ + 1) prev_.clear();  // support_prev: the previous frame only
  prev_frame_ = frame;
  used_.assign(n, 0);
  scores_.clear();
  cur_.clear();
  for (std::size_t j = 0; j < n; ++j)
    if (usable(dets[j])) {
      used_[j] = 1;
      scores_.push_back(dets[j].score);
    }
  // The frame's scores enter the window in ascending order (the order of a
  // frame's detections then does not matter).
  std::sort(scores_.begin(), scores_.end());
  for (double s : scores_) {
    if (ring_.size() < window_) {
      ring_.push_back(s);
    } else {
      sorted_.erase(std::lower_bound(sorted_.begin(), sorted_.end(), ring_[head_]));
      ring_[head_] = s;
      head_ = (head_ + 1) % window_;
    }
    sorted_.insert(std::upper_bound(sorted_.begin(), sorted_.end(), s), s);
  }
  feat_.resize(n);
  prob_.assign(n, 0.0);
  const double H = height > 0 ? double(height) : 1.0;
  for (std::size_t j = 0; j < n; ++j) {
    Features& f = feat_[j];
    f.fill(0.0);
    if (!used_[j]) continue;
    const Detection& d = dets[j];
    double ov = 0, ov_higher = 0, sup = 0;
    for (std::size_t k = 0; k < n; ++k) {
      if (k == j || !used_[k]) continue;
      const double o = iou(d.box, dets[k].box);
      ov = std::max(ov, o);
      if (dets[k].score > d.score) ov_higher = std::max(ov_higher, o);
    }
    for (const Box& b : prev_) sup = std::max(sup, iou(d.box, b));
    f = {quantile(d.score), d.score, std::log(d.box.h / H), std::log(d.box.w / d.box.h), d.box.bottom() / H, ov,
         ov_higher, sup};
    prob_[j] = probability(f);
    cur_.push_back(d.box);
  }
  prev_.swap(cur_);
}

namespace {

bool is_file(const std::string& p) {
  std::error_code ec;
  return std::filesystem::is_regular_file(p, ec);
}

// The family of a det file's MOTChallenge folder (SEQ/det/det.txt beside SEQ/seqinfo.ini), "" if it is not in one.
std::string family_of_det_file(const std::string& det_file, std::string* seq) {
  namespace fs = std::filesystem;
  const fs::path det(det_file);
  const fs::path folder = det.parent_path().parent_path();
  std::error_code ec;
  if (det.parent_path().filename() != "det" || !fs::is_regular_file(folder / "seqinfo.ini", ec)) return "";
  const std::string name = fs::absolute(folder, ec).filename().string();
  *seq = name;
  for (const auto& [tag, fam] : {std::pair{"-DPM", "dpm"}, {"-FRCNN", "frcnn"}, {"-SDP", "sdp"}})
    if (name.find(tag) != std::string::npos) return fam;
  for (const char* p : {"MOT16-", "MOT17-", "MOT20-"})
    if (name.rfind(p, 0) == 0) return "generic";
  return "acf";  // a MOTChallenge folder of another benchmark: MOT15's public detections are ACF
}

}  // namespace

ActivePolicyChoice choose_active_policy(const std::string& family, const std::string& detector_kind,
                                        const std::string& det_file, const std::string& dir) {
  ActivePolicyChoice c;
  const auto file_of = [&](const std::string& name) { return (std::filesystem::path(dir) / (name + ".json")).string(); };
  if (family.empty()) throw InputError("detector.family: must not be empty (auto, none, a family name or a file)");
  if (family == "none") return {"", "none", "detector.family none: scores are not read"};
  const bool is_path = family.find('/') != std::string::npos ||
                       (family.size() > 5 && family.compare(family.size() - 5, 5, ".json") == 0);
  if (is_path) {
    if (!is_file(family)) throw InputError("detector.family: no Active policy file " + family);
    return {family, family, "detector.family names the file"};
  }
  if (family != "auto") {
    const std::string f = file_of(family);
    if (!is_file(f))
      throw InputError("detector.family: no Active policy file " + f + " for family '" + family +
                       "' (train one: training/active_policy.py --family " + family + " --seq SEQ_DIR ...)");
    return {f, family, "detector.family " + family};
  }
  std::string seq;
  if (detector_kind == "builtin") {
    c.family = "builtin", c.why = "the built-in detector";
  } else if (detector_kind == "file" && !(c.family = family_of_det_file(det_file, &seq)).empty()) {
    c.why = "the MOTChallenge folder " + seq;
  } else {
    c.family = "generic", c.why = "a " + detector_kind + " detector of unknown family";
  }
  c.path = file_of(c.family);
  if (!is_file(c.path) && c.family != "generic") {
    c.why += " (no " + c.family + " policy: the generic one)";
    c.family = "generic";
    c.path = file_of("generic");
  }
  if (!is_file(c.path)) throw InputError("detector.family: auto: no Active policy file " + c.path);
  return c;
}

}  // namespace cuetrack
