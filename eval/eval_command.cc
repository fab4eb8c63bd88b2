#include "eval/eval_command.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <ostream>
#include <system_error>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/mot_format.h"
#include "eval/metrics.h"

namespace cuetrack {
namespace {

namespace fs = std::filesystem;

struct SeqFiles {
  std::string name, gt, res;
};

bool is_dir(const std::string& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}
bool is_file(const std::string& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

// A readable name for a single gt file: ".../SEQ/gt/gt.txt" and
// ".../SEQ/gt.txt" give SEQ, "SEQ_gt.csv" gives SEQ, anything else its stem.
std::string name_from_gt_file(const fs::path& p) {
  fs::path dir = fs::absolute(p).lexically_normal().parent_path();
  if (p.stem() == "gt") {
    if (dir.filename() == "gt") dir = dir.parent_path();
    if (!dir.filename().empty()) return dir.filename().string();
  }
  std::string stem = p.stem().string();
  if (stem.size() > 3 && stem.ends_with("_gt")) stem.resize(stem.size() - 3);
  return stem;
}

// The gt file of sequence folder `seq`: SEQ/gt/gt.txt (MOTChallenge), or
// SEQ/gt.txt (py-motmetrics' data layout); empty when it has neither.
std::string gt_file_in(const fs::path& seq) {
  for (const fs::path& p : {seq / "gt" / "gt.txt", seq / "gt.txt"})
    if (is_file(p.string())) return p.string();
  return {};
}

std::vector<SeqFiles> discover(const EvalOptions& opt) {
  if (opt.gt.empty()) throw InputError("--gt: no ground truth given");
  if (opt.res.empty()) throw InputError("--res: no result given");
  if (is_file(opt.gt)) {
    if (!is_file(opt.res))
      throw InputError(opt.res + ": " + (is_dir(opt.res) ? "is a folder, but --gt is a single file" : "no such file"));
    return {{name_from_gt_file(opt.gt), opt.gt, opt.res}};
  }
  if (!is_dir(opt.gt)) throw InputError(opt.gt + ": no such file or folder");
  if (!is_dir(opt.res))
    throw InputError(opt.res + ": " + (is_file(opt.res) ? "is a file, but --gt is a folder" : "no such folder"));

  std::vector<SeqFiles> seqs;
  const fs::path root(opt.gt), res(opt.res);
  // The root may itself be one sequence folder.
  if (const std::string gt = gt_file_in(root); !gt.empty()) {
    fs::path p = fs::absolute(root).lexically_normal();
    if (p.filename().empty()) p = p.parent_path();  // "SEQ/" ends in an empty name
    const std::string name = p.filename().string();
    seqs.push_back({name, gt, (res / (name + ".txt")).string()});
  } else {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(root, ec)) {
      if (!e.is_directory()) continue;
      const std::string gt = gt_file_in(e.path());
      if (gt.empty()) continue;  // e.g. test sequences without gt
      const std::string name = e.path().filename().string();
      seqs.push_back({name, gt, (res / (name + ".txt")).string()});
    }
    if (ec) throw InputError(opt.gt + ": cannot list folder: " + ec.message());
    std::sort(seqs.begin(), seqs.end(), [](const SeqFiles& a, const SeqFiles& b) { return a.name < b.name; });
  }
  if (seqs.empty()) throw InputError(opt.gt + ": no SEQ/gt/gt.txt (or SEQ/gt.txt) found under this folder");
  // Decision: a missing result file is an error, as in TrackEval, rather than
  // a silently perfect-recall-zero row that would drag the combined scores.
  for (const auto& s : seqs)
    if (!is_file(s.res)) throw InputError(s.res + ": missing result file for sequence " + s.name);
  return seqs;
}

bool parse_rules(const std::string& s, EvalRules& r) {
  if (s == "mot15") return r = EvalRules::Mot15, true;
  if (s == "mot17") return r = EvalRules::Mot17, true;
  if (s == "mot20") return r = EvalRules::Mot20, true;
  return false;
}

nlohmann::json to_json(const EvalMetrics& m) {
  nlohmann::json j;
  j["HOTA"] = m.hota;
  j["DetA"] = m.deta;
  j["AssA"] = m.assa;
  j["LocA"] = m.loca;
  j["DetRe"] = m.detre;
  j["DetPr"] = m.detpr;
  j["AssRe"] = m.assre;
  j["AssPr"] = m.asspr;
  j["MOTA"] = m.mota;
  j["MOTP"] = m.motp;
  j["IDF1"] = m.idf1;
  j["IDP"] = m.idp;
  j["IDR"] = m.idr;
  j["Recall"] = m.recall;
  j["Precision"] = m.precision;
  j["GT_IDs"] = m.gt_ids;
  j["MT"] = m.mt;
  j["PT"] = m.pt;
  j["ML"] = m.ml;
  j["FP"] = m.fp;
  j["FN"] = m.fn;
  j["IDSW"] = m.idsw;
  j["Frag"] = m.frag;
  j["TP"] = m.tp;
  j["GT_boxes"] = m.gt_boxes;
  j["Res_boxes"] = m.res_boxes;
  j["Res_dropped"] = m.res_dropped;
  j["Frames"] = m.frames;
  j["HOTA_per_alpha"] = m.hota_per_alpha;
  return j;
}

void table_row(std::ostream& out, const std::string& name, const std::string& rules, const EvalMetrics& m) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "%-22s %-6s %7.3f %7.3f %7.3f %7.3f %7.3f %7.3f %7.3f %7.3f %7.3f %7.3f %7.3f %5lld %4lld %4lld %4lld "
                "%7lld %7lld %5lld %5lld %8lld %8lld\n",
                name.c_str(), rules.c_str(), 100 * m.hota, 100 * m.deta, 100 * m.assa, 100 * m.loca, 100 * m.mota,
                100 * m.motp, 100 * m.idf1, 100 * m.idp, 100 * m.idr, 100 * m.recall, 100 * m.precision, m.gt_ids,
                m.mt, m.pt, m.ml, m.fp, m.fn, m.idsw, m.frag, m.gt_boxes, m.res_boxes);
  out << buf;
}

void table(std::ostream& out, const std::vector<SequenceEval>& seqs, const EvalMetrics& all) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "%-22s %-6s %7s %7s %7s %7s %7s %7s %7s %7s %7s %7s %7s %5s %4s %4s %4s %7s %7s %5s %5s %8s %8s\n",
                "Sequence", "Rules", "HOTA", "DetA", "AssA", "LocA", "MOTA", "MOTP", "IDF1", "IDP", "IDR", "Rcll",
                "Prcn", "GT", "MT", "PT", "ML", "FP", "FN", "IDSW", "Frag", "GTboxes", "Resboxes");
  out << buf;
  for (const auto& s : seqs) table_row(out, s.name, rules_name(s.rules), s.metrics);
  table_row(out, "COMBINED", "", all);
  out << "(percent; MOTP and LocA are mean IoU of the matches; IoU >= 0.5 for CLEAR and IDF1)\n";
}

}  // namespace

int run_eval(const EvalOptions& opt, std::ostream& out, std::ostream& err) {
  try {
    EvalRules forced = EvalRules::Mot15;
    const bool auto_rules = opt.rules.empty() || opt.rules == "auto";
    if (!auto_rules && !parse_rules(opt.rules, forced))
      throw InputError("--rules: unknown value '" + opt.rules + "' (expected auto, mot15, mot17 or mot20)");

    std::vector<SequenceEval> seqs;
    for (const auto& f : discover(opt)) {
      const auto gt = read_mot_file(f.gt);
      const auto res = read_mot_file(f.res);
      const EvalRules rules = auto_rules ? detect_rules(gt, f.gt) : forced;
      seqs.push_back(evaluate(f.name, gt, res, rules, f.gt, f.res));
    }
    const EvalMetrics all = combine(seqs);

    if (opt.json) {
      nlohmann::json j;
      j["sequences"] = nlohmann::json::array();
      for (const auto& s : seqs)
        j["sequences"].push_back({{"name", s.name}, {"rules", rules_name(s.rules)}, {"metrics", to_json(s.metrics)}});
      j["combined"] = to_json(all);
      j["iou_threshold"] = 0.5;
      out << j.dump(2) << "\n";
    } else {
      table(out, seqs, all);
    }
    return 0;
  } catch (const InputError& e) {
    err << "error: " << e.what() << "\n";
  } catch (const fs::filesystem_error& e) {
    err << "error: " << e.what() << "\n";
  } catch (const std::bad_alloc&) {
    err << "error: out of memory while evaluating\n";
  }
  return 1;
}

}  // namespace cuetrack
