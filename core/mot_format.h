// MOTChallenge text files: det.txt, gt.txt and result files.
//
// One box per line, comma separated:
//   frame,id,left,top,width,height,conf[,c8,c9,c10]
// MOT15 files carry world coordinates in c8..c10 (-1 when unknown); MOT17 and
// MOT20 ground truth carries consider-flag (conf), class (c8) and visibility
// (c9). Ids written as floats ("3.0") are accepted when integral.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "core/box.h"

namespace cuetrack {

struct MotRow {
  int frame = 0;
  int id = -1;
  Box box;
  double conf = 1.0;  // column 7: detector score, or the consider flag in MOT17 gt
  double c8 = -1;     // column 8: MOT15 world x / MOT17 class
  double c9 = -1;     // column 9: MOT15 world y / MOT17 visibility
  double c10 = -1;    // column 10: MOT15 world z
  int columns = 0;    // how many columns the line had (6..10)
  int line = 0;       // 1-based line number in its file
};

// Parses text; `name` is used in error messages ("name:line: reason").
// Blank lines and lines starting with '#' are skipped. Throws InputError on a
// malformed line: fewer than 6 columns, a non-number, a non-integral or
// non-positive frame, a non-integral id, a negative or non-finite size.
std::vector<MotRow> parse_mot_text(std::string_view text, const std::string& name);

// Reads and parses a file. Throws InputError when it cannot be read.
std::vector<MotRow> read_mot_file(const std::string& path);

// Writes one result line: frame,id,left,top,width,height,conf,-1,-1,-1
std::string format_mot_result(int frame, int id, const Box& b, double conf);

}  // namespace cuetrack
