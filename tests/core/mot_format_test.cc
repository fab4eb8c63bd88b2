#include "core/mot_format.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/support/input_error.h"

using namespace cuetrack;
using cuetrack::testing::message_of;

TEST(MotFormat, ParsesMot15Detection) {
  auto rows = parse_mot_text("1,-1,500,158,30.979,70.299,93.673,-3.70694,-7.16689,0\n", "det.txt");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].frame, 1);
  EXPECT_EQ(rows[0].id, -1);
  EXPECT_DOUBLE_EQ(rows[0].box.w, 30.979);
  EXPECT_DOUBLE_EQ(rows[0].conf, 93.673);
  EXPECT_EQ(rows[0].columns, 10);
  EXPECT_EQ(rows[0].line, 1);
}

TEST(MotFormat, ParsesSevenColumnsFloatIdsBlankLinesAndCrlf) {
  auto rows = parse_mot_text("2,-1,915.8,481.4,93.5,113.6,1\r\n\n3,4.0,1,2,3,4,1,1,0.5\r\n", "x");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].columns, 7);
  EXPECT_EQ(rows[1].id, 4);
  EXPECT_EQ(rows[1].line, 3);
  EXPECT_DOUBLE_EQ(rows[1].c9, 0.5);
}

TEST(MotFormat, ErrorNamesFileAndLine) {
  EXPECT_EQ(message_of([] { parse_mot_text("1,-1,1,2,3,4,1\n2,-1,abc,2,3,4,1\n", "seq/det/det.txt"); }),
            "seq/det/det.txt:2: column 3 is not a number: 'abc'");
}

TEST(MotFormat, RejectsShortLinesBadFramesAndNegativeSizes) {
  EXPECT_THROW(parse_mot_text("1,2,3\n", "f"), InputError);
  EXPECT_THROW(parse_mot_text("0,1,1,1,1,1\n", "f"), InputError);
  EXPECT_THROW(parse_mot_text("1.5,1,1,1,1,1\n", "f"), InputError);
  EXPECT_THROW(parse_mot_text("1,1,1,1,-1,1\n", "f"), InputError);
  EXPECT_THROW(parse_mot_text("1,1,1,1,1,1,1,1,1,1,1\n", "f"), InputError);
  EXPECT_THROW(parse_mot_text("1,1,1,,1,1\n", "f"), InputError);
}

TEST(MotFormat, MissingFileIsAnInputError) {
  EXPECT_THROW(read_mot_file("/nonexistent/det.txt"), InputError);
}

TEST(MotFormat, FormatsResultLine) {
  EXPECT_EQ(format_mot_result(3, 7, Box{1.5, 2, 30, 60.25}, 0.9), "3,7,1.50,2.00,30.00,60.25,0.9,-1,-1,-1");
}

// Found by tests/fuzz/mot_format_fuzz (corpus/mot_format_fuzz/huge.txt): a
// det.txt may carry 1e300; the writer's fixed 160-byte buffer cut the
// 300-digit "%.2f" short, so the result line did not parse back.
TEST(MotFormat, HugeValuesRoundTripThroughTheWriter) {
  const auto rows = parse_mot_text("1,1,1e300,1,1e300,1\n", "det.txt");
  ASSERT_EQ(rows.size(), 1u);
  const std::string line = format_mot_result(rows[0].frame, rows[0].id, rows[0].box, rows[0].conf);
  EXPECT_GT(line.size(), 600u);
  const auto back = parse_mot_text(line, "res.txt");
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].columns, 10);
  EXPECT_DOUBLE_EQ(back[0].box.x, 1e300);
  EXPECT_DOUBLE_EQ(back[0].box.w, 1e300);
  EXPECT_DOUBLE_EQ(back[0].box.h, 1);
}
