#include "eval/reid_eval.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <ostream>
#include <regex>
#include <set>

#include <opencv2/imgcodecs.hpp>

#include "core/error.h"

namespace cuetrack {
namespace fs = std::filesystem;

namespace {

std::regex compile(const std::string& re, const char* key) {
  try {
    return std::regex(re);
  } catch (const std::regex_error& e) {
    throw InputError(std::string(key) + ": bad regular expression '" + re + "': " + e.what());
  }
}

std::vector<std::string> images_in(const std::string& dir, const char* what) {
  std::error_code ec;
  if (dir.empty()) throw InputError(std::string("--") + what + ": a folder of crops is needed");
  if (!fs::is_directory(dir, ec)) throw InputError(dir + ": not a folder (--" + what + ")");
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file()) continue;
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp") out.push_back(e.path().string());
  }
  if (ec) throw InputError(dir + ": " + ec.message());
  std::sort(out.begin(), out.end());
  if (out.empty()) throw InputError(dir + ": no images (.jpg, .jpeg, .png, .bmp) (--" + what + ")");
  return out;
}

}  // namespace

std::string reid_identity(const std::string& name, const std::string& id_regex) {
  if (id_regex.empty()) {
    const auto p = name.find('_');
    if (p == 0 || p == std::string::npos)
      throw InputError(name + ": no identity prefix before a '_' (use --id-regex)");
    return name.substr(0, p);
  }
  const std::regex re = compile(id_regex, "--id-regex");
  std::smatch m;
  if (!std::regex_search(name, m, re)) throw InputError(name + ": --id-regex '" + id_regex + "' does not match");
  return m.size() > 1 ? m[1].str() : m[0].str();
}

std::string reid_camera(const std::string& name, const std::string& camera_regex) {
  std::smatch m;
  if (!camera_regex.empty()) {
    const std::regex re = compile(camera_regex, "--camera-regex");
    if (!std::regex_search(name, m, re)) return "";
    return m.size() > 1 ? m[1].str() : m[0].str();
  }
  const auto p = name.find('_');
  if (p == std::string::npos) return "";
  static const std::regex cam("^(?:c|cam)(\\d+)", std::regex::icase);
  const std::string rest = name.substr(p + 1);
  if (std::regex_search(rest, m, cam)) return m[1].str();
  return "";
}

ReidMetrics reid_metrics(const std::vector<std::vector<float>>& probe, const std::vector<std::string>& pid,
                         const std::vector<std::string>& pcam, const std::vector<std::vector<float>>& gallery,
                         const std::vector<std::string>& gid, const std::vector<std::string>& gcam,
                         const std::vector<int>& same_file) {
  ReidMetrics r;
  const int ks[4] = {1, 5, 10, 20};
  double ap_sum = 0;
  std::vector<std::pair<double, int>> order;
  for (std::size_t q = 0; q < probe.size(); ++q) {
    order.clear();
    for (std::size_t g = 0; g < gallery.size(); ++g) {
      if (!same_file.empty() && same_file[q] == int(g)) continue;
      if (gid[g] == pid[q] && !pcam[q].empty() && gcam[g] == pcam[q]) continue;
      if (gallery[g].size() != probe[q].size()) throw InputError("reid-eval: features of different sizes");
      const double s = std::inner_product(probe[q].begin(), probe[q].end(), gallery[g].begin(), 0.0);
      order.push_back({-s, int(g)});
    }
    std::stable_sort(order.begin(), order.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    int hits = 0, first = -1;
    double ap = 0;
    for (std::size_t k = 0; k < order.size(); ++k) {
      if (gid[std::size_t(order[k].second)] != pid[q]) continue;
      if (first < 0) first = int(k);
      ++hits;
      ap += double(hits) / double(k + 1);
    }
    if (hits == 0) {
      ++r.skipped;
      continue;
    }
    ++r.queries;
    ap_sum += ap / hits;
    for (int i = 0; i < 4; ++i) r.rank[i] += first < ks[i];
  }
  if (r.queries > 0) {
    for (double& x : r.rank) x = 100.0 * x / r.queries;
    r.map = 100.0 * ap_sum / r.queries;
  }
  return r;
}

int run_reid_eval(const ReidEvalOptions& opt, std::ostream& out, std::ostream& err) {
  try {
    FeaturesConfig fc = opt.features;
    if (!opt.model.empty()) fc.model = opt.model;
    if (fc.kind != "cnn" && fc.kind != "histogram")
      throw InputError("features.kind: reid-eval needs cnn or histogram, got '" + fc.kind + "'");
    const auto probe = images_in(opt.probe, "probe");
    const auto gallery = images_in(opt.gallery, "gallery");
    std::error_code ec;
    const bool one_folder = fs::equivalent(opt.probe, opt.gallery, ec);
    const auto ex = make_appearance_extractor(fc);
    const auto t0 = std::chrono::steady_clock::now();
    auto embed = [&](const std::vector<std::string>& files, std::vector<std::vector<float>>& feats,
                     std::vector<std::string>& ids, std::vector<std::string>& cams) {
      int known = 0;
      for (const auto& f : files) {
        const std::string name = fs::path(f).filename().string();
        ids.push_back(reid_identity(name, opt.id_regex));
        cams.push_back(reid_camera(name, opt.camera_regex));
        known += !cams.back().empty();
        const cv::Mat img = cv::imread(f, cv::IMREAD_COLOR);
        if (img.empty()) throw InputError(f + ": cannot read the image");
        std::vector<Detection> d(1);
        d[0].box = {0, 0, double(img.cols), double(img.rows)};
        ex->extract(img, d);
        feats.push_back(std::move(d[0].feature));
      }
      return known;
    };
    std::vector<std::vector<float>> pf, gf;
    std::vector<std::string> pid, pcam, gid, gcam;
    const int pk = embed(probe, pf, pid, pcam);
    const int gk = embed(gallery, gf, gid, gcam);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::vector<int> same;
    if (one_folder) {
      same.resize(probe.size());
      std::iota(same.begin(), same.end(), 0);
    }
    const ReidMetrics m = reid_metrics(pf, pid, pcam, gf, gid, gcam, same);
    const std::set<std::string> pids(pid.begin(), pid.end()), gids(gid.begin(), gid.end());
    out << "probe    " << opt.probe << ": " << probe.size() << " images, " << pids.size() << " identities, "
        << pk << " with a camera\n";
    out << "gallery  " << opt.gallery << ": " << gallery.size() << " images, " << gids.size() << " identities, "
        << gk << " with a camera\n";
    char buf[256];
    std::snprintf(buf, sizeof buf, "%.2f ms per image", 1000.0 * secs / double(probe.size() + gallery.size()));
    out << "features " << ex->name() << (fc.kind == "cnn" ? " " + fc.model : std::string()) << " (" << ex->dimension()
        << "-d), " << buf << "\n";
    out << "excluded same identity + same camera: " << (pk + gk > 0 ? "yes, where both cameras are known" : "no (no camera in the names)")
        << (one_folder ? "; and each query's own file" : "") << "\n";
    out << "queries  " << m.queries << " (" << m.skipped << " without a true match in the gallery, not counted)\n";
    std::snprintf(buf, sizeof buf, "rank-1 %.1f  rank-5 %.1f  rank-10 %.1f  rank-20 %.1f  mAP %.1f\n", m.rank[0],
                  m.rank[1], m.rank[2], m.rank[3], m.map);
    out << buf;
    if (m.queries == 0) {
      err << "reid-eval: no query has a true match in the gallery (check --id-regex)\n";
      return 1;
    }
    return 0;
  } catch (const InputError& e) {
    err << e.what() << "\n";
    return 1;
  }
}

}  // namespace cuetrack
