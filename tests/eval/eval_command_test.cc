// run_eval: file discovery, output formats, exit codes and error messages.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "eval/eval_command.h"

using namespace cuetrack;
namespace fs = std::filesystem;

namespace {

const std::string kTud = std::string(CUETRACK_SHARED_DIR) + "/data/metrics-reference/TUD";

// A fresh scratch folder per test, removed afterwards.
class EvalCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("cuetrack_eval_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::string& rel, const std::string& text) {
    const fs::path p = dir_ / rel;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p.string();
  }
  int run(const EvalOptions& o) {
    out_.str("");
    err_.str("");
    return run_eval(o, out_, err_);
  }

  fs::path dir_;
  std::ostringstream out_, err_;
};

// Two-frame sequences with one object; `res` may switch its id.
const char* kGtA = "1,1,0,0,10,10,1,-1,-1,-1\n2,1,0,0,10,10,1,-1,-1,-1\n";
const char* kResA = "1,5,0,0,10,10,1,-1,-1,-1\n2,6,0,0,10,10,1,-1,-1,-1\n";
const char* kGtB = "1,1,0,0,10,10,1,1,1\n1,2,50,0,10,10,0,7,1\n";
const char* kResB = "1,1,0,0,10,10,1,-1,-1,-1\n1,2,50,0,10,10,1,-1,-1,-1\n";

}  // namespace

TEST_F(EvalCommand, TwoFilesPrintTableWithCombinedRow) {
  if (!fs::exists(kTud + "/TUD-Campus/gt.txt")) GTEST_SKIP() << "reference data not found under " << kTud;
  EvalOptions o;
  o.gt = kTud + "/TUD-Campus/gt.txt";
  o.res = kTud + "/TUD-Campus/test.txt";
  ASSERT_EQ(run(o), 0) << err_.str();
  const std::string t = out_.str();
  EXPECT_NE(t.find("TUD-Campus"), std::string::npos) << t;
  EXPECT_NE(t.find("mot15"), std::string::npos) << t;
  EXPECT_NE(t.find("COMBINED"), std::string::npos) << t;
  EXPECT_NE(t.find(" 39.140 "), std::string::npos) << t;  // HOTA
  EXPECT_NE(t.find(" 52.646 "), std::string::npos) << t;  // MOTA 0.526462
  EXPECT_TRUE(err_.str().empty());
}

TEST_F(EvalCommand, FoldersMatchSequencesByNameAndJsonCombines) {
  write("gt/SEQ-A/gt/gt.txt", kGtA);
  write("gt/SEQ-B/gt/gt.txt", kGtB);
  write("gt/SEQ-C/seqinfo.ini", "[Sequence]\nname=SEQ-C\n");  // no gt: not a sequence to score
  write("res/SEQ-A.txt", kResA);
  write("res/SEQ-B.txt", kResB);
  EvalOptions o;
  o.gt = (dir_ / "gt").string();
  o.res = (dir_ / "res").string();
  o.json = true;
  ASSERT_EQ(run(o), 0) << err_.str();
  const auto j = nlohmann::json::parse(out_.str());
  ASSERT_EQ(j["sequences"].size(), 2u);
  EXPECT_EQ(j["sequences"][0]["name"], "SEQ-A");
  EXPECT_EQ(j["sequences"][0]["rules"], "mot15");
  EXPECT_EQ(j["sequences"][0]["metrics"]["IDSW"], 1);
  EXPECT_DOUBLE_EQ(j["sequences"][0]["metrics"]["MOTA"].get<double>(), 0.5);
  EXPECT_EQ(j["sequences"][1]["rules"], "mot17");
  EXPECT_EQ(j["sequences"][1]["metrics"]["Res_dropped"], 1);
  EXPECT_EQ(j["sequences"][1]["metrics"]["FP"], 0);
  // Combined: 3 gt boxes, 3 matches, 1 switch.
  EXPECT_EQ(j["combined"]["GT_boxes"], 3);
  EXPECT_NEAR(j["combined"]["MOTA"].get<double>(), 2.0 / 3.0, 1e-12);
  EXPECT_EQ(j["combined"]["HOTA_per_alpha"].size(), 19u);
}

TEST_F(EvalCommand, ForcedRulesOverrideDetection) {
  const auto gt = write("b/gt.txt", kGtB), res = write("b/res.txt", kResB);
  EvalOptions o{gt, res, true, "mot15"};
  ASSERT_EQ(run(o), 0) << err_.str();
  const auto j = nlohmann::json::parse(out_.str());
  EXPECT_EQ(j["sequences"][0]["rules"], "mot15");
  EXPECT_EQ(j["sequences"][0]["name"], "b");
  // MOT15 drops the zero-marked row (column 7 = 0) but has no distractor
  // step: the result on it is a false positive.
  EXPECT_EQ(j["combined"]["GT_boxes"], 1);
  EXPECT_EQ(j["combined"]["FP"], 1);
}

TEST_F(EvalCommand, MissingResultFileInFolderModeIsNamed) {
  write("gt/SEQ-A/gt/gt.txt", kGtA);
  write("gt/SEQ-B/gt/gt.txt", kGtB);
  write("res/SEQ-A.txt", kResA);
  EvalOptions o{(dir_ / "gt").string(), (dir_ / "res").string()};
  EXPECT_EQ(run(o), 1);
  EXPECT_NE(err_.str().find((dir_ / "res" / "SEQ-B.txt").string() + ": missing result file for sequence SEQ-B"),
            std::string::npos)
      << err_.str();
  EXPECT_TRUE(out_.str().empty());
}

TEST_F(EvalCommand, MalformedLineNamesFileAndLine) {
  const auto gt = write("gt.txt", kGtA);
  const auto res = write("res.txt", "1,5,0,0,10,10,1\n2,5,0,zero,10,10,1\n");
  EXPECT_EQ(run({gt, res}), 1);
  EXPECT_NE(err_.str().find(res + ":2: column 4 is not a number"), std::string::npos) << err_.str();
}

TEST_F(EvalCommand, MissingFilesAndBadOptionsAreClearErrors) {
  const auto gt = write("gt.txt", kGtA);
  EXPECT_EQ(run({gt, (dir_ / "nope.txt").string()}), 1);
  EXPECT_NE(err_.str().find("nope.txt: no such file"), std::string::npos) << err_.str();
  EXPECT_EQ(run({(dir_ / "absent").string(), gt}), 1);
  EXPECT_NE(err_.str().find("absent: no such file or folder"), std::string::npos) << err_.str();
  fs::create_directories(dir_ / "empty");
  EXPECT_EQ(run({(dir_ / "empty").string(), dir_.string()}), 1);
  EXPECT_NE(err_.str().find("no SEQ/gt/gt.txt (or SEQ/gt.txt) found"), std::string::npos) << err_.str();
  EXPECT_EQ(run({gt, gt, false, "mot16"}), 1);
  EXPECT_NE(err_.str().find("--rules: unknown value 'mot16'"), std::string::npos) << err_.str();
  EXPECT_EQ(run({gt, dir_.string()}), 1);
  EXPECT_NE(err_.str().find("is a folder, but --gt is a single file"), std::string::npos) << err_.str();
}

TEST_F(EvalCommand, DuplicateIdIsAnErrorNotACrash) {
  const auto gt = write("gt.txt", kGtA);
  const auto res = write("res.txt", "1,5,0,0,10,10,1\n1,5,20,0,10,10,1\n");
  EXPECT_EQ(run({gt, res}), 1);
  EXPECT_NE(err_.str().find(res + ":2: id 5 occurs twice in frame 1 (also line 1)"), std::string::npos) << err_.str();
}

TEST_F(EvalCommand, ReferenceLayoutFolderGivesTheCombinedRow) {
  // py-motmetrics' layout: ROOT/SEQ/gt.txt; results copied to RES/SEQ.txt.
  if (!fs::exists(kTud + "/TUD-Campus/gt.txt")) GTEST_SKIP() << "reference data not found under " << kTud;
  // The two sequences of the devkit's table, copied (the reference folder
  // holds other cases too).
  for (const char* seq : {"TUD-Campus", "TUD-Stadtmitte"}) {
    fs::create_directories(dir_ / "res");
    fs::create_directories(dir_ / "gt" / seq);
    fs::copy_file(kTud + "/" + seq + "/gt.txt", dir_ / "gt" / seq / "gt.txt");
    fs::copy_file(kTud + "/" + seq + "/test.txt", dir_ / "res" / (std::string(seq) + ".txt"));
  }
  ASSERT_EQ(run({(dir_ / "gt").string(), (dir_ / "res").string()}), 0) << err_.str();
  const std::string t = out_.str();
  EXPECT_LT(t.find("TUD-Campus"), t.find("TUD-Stadtmitte")) << t;
  // COMBINED row: name, HOTA, DetA, AssA, LocA, MOTA, ... (no rules column).
  const auto at = t.find("\nCOMBINED");
  ASSERT_NE(at, std::string::npos) << t;
  std::istringstream row(t.substr(at + 1, t.find('\n', at + 1) - at - 1));
  std::vector<std::string> cells;
  for (std::string c; row >> c;) cells.push_back(c);
  ASSERT_GE(cells.size(), 6u) << t;
  EXPECT_EQ(cells[1], "39.996");  // HOTA
  EXPECT_EQ(cells[2], "39.768");  // DetA
  EXPECT_EQ(cells[3], "41.245");  // AssA
  EXPECT_EQ(cells[4], "73.248");  // LocA
  EXPECT_EQ(cells[5], "55.512");  // MOTA 0.555116
}

TEST_F(EvalCommand, ZeroMarkedMot15GtMatchesTrackEval) {
  const std::string seq = kTud + "/TUD-Campus-zero-marked";
  if (!fs::exists(seq + "/gt.txt")) GTEST_SKIP() << "reference data not found under " << seq;
  ASSERT_EQ(run({seq + "/gt.txt", seq + "/test.txt", true}), 0) << err_.str();
  const auto j = nlohmann::json::parse(out_.str());
  EXPECT_EQ(j["sequences"][0]["rules"], "mot15");  // --rules auto
  EXPECT_EQ(j["combined"]["GT_boxes"], 338);
  EXPECT_EQ(j["combined"]["FP"], 29);
  EXPECT_EQ(j["combined"]["FN"], 145);
  EXPECT_NEAR(j["combined"]["MOTA"].get<double>(), 0.47041, 5e-6);
  EXPECT_NEAR(j["combined"]["HOTA"].get<double>(), 0.39769, 5e-6);
}

TEST_F(EvalCommand, Mot20FileNameSelectsMot20Rules) {
  const auto gt = write("MOT20-01_gt.csv", "1,1,0,0,10,10,1,1,1\n1,2,50,0,10,10,0,6,1\n");
  const auto res = write("MOT20-01.txt", "1,1,0,0,10,10,1,-1,-1,-1\n1,2,50,0,10,10,1,-1,-1,-1\n");
  ASSERT_EQ(run({gt, res, true}), 0) << err_.str();
  const auto j = nlohmann::json::parse(out_.str());
  EXPECT_EQ(j["sequences"][0]["name"], "MOT20-01");
  EXPECT_EQ(j["sequences"][0]["rules"], "mot20");
  EXPECT_EQ(j["combined"]["FP"], 0);
}
