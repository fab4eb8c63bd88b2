// CTW1 tensor files (pipeline/nn/ctw.h): round trip, shape checks, and
// corrupt or cut files failing with InputError naming the file.
#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "pipeline/nn/ctw.h"
#include "tests/pipeline/scoring/learned_fixture.h"
#include "tests/support/input_error.h"

namespace cuetrack {
namespace {

using testing::message_of;

TEST(Ctw, RoundTripAndShapeChecks) {
  std::vector<CtwTensor> t(2);
  t[0] = {"a.weight", {2, 3}, {1, 2, 3, 4, 5, 6}};
  t[1] = {"a.bias", {2}, {7, 8}};
  const std::string p = testing::temp_path("rt.ctw");
  CtwFile::save(p, t);
  const CtwFile f = CtwFile::load(p);
  ASSERT_EQ(f.tensors().size(), 2u);
  EXPECT_EQ(f.get("a.weight", {2, 3}).data[5], 6.f);
  EXPECT_EQ(f.get("a.weight", {0, 3}).dim(0), 2u);
  EXPECT_NE(message_of([&] { f.get("a.weight", {3, 2}); }).find("rt.ctw: tensor 'a.weight': expected shape [3, 2], got [2, 3]"),
            std::string::npos);
  EXPECT_NE(message_of([&] { f.get("b", {1}); }).find("tensor 'b' is missing"), std::string::npos);
  EXPECT_NE(message_of([&] { f.get("a.bias", {2, 1}); }).find("expected 2 axes"), std::string::npos);
}

TEST(Ctw, CorruptFilesThrowInputErrorNamingTheFile) {
  EXPECT_NE(message_of([] { CtwFile::load("/nonexistent/m.ctw"); }).find("/nonexistent/m.ctw: cannot open"),
            std::string::npos);
  const std::string p = testing::temp_path("bad.ctw");
  {
    std::ofstream(p, std::ios::binary) << "NOPE1234";
  }
  EXPECT_NE(message_of([&] { CtwFile::load(p); }).find("bad magic"), std::string::npos);
  // A valid file cut at every length: always InputError, never a crash.
  std::vector<CtwTensor> t(1);
  t[0] = {"x.weight", {4, 4}, std::vector<float>(16, 1.f)};
  const std::string good = testing::temp_path("good.ctw");
  CtwFile::save(good, t);
  std::ifstream in(good, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    {
      std::ofstream(p, std::ios::binary) << bytes.substr(0, n);
    }
    EXPECT_THROW(CtwFile::load(p), InputError) << n;
  }
  {
    std::ofstream(p, std::ios::binary) << bytes << "xx";
  }
  EXPECT_NE(message_of([&] { CtwFile::load(p); }).find("trailing bytes"), std::string::npos);
}

}  // namespace
}  // namespace cuetrack
