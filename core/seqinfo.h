// MOTChallenge sequence folders: seqinfo.ini and the img1/ det/ gt/ layout.
#pragma once

#include <optional>
#include <string>

namespace cuetrack {

struct SeqInfo {
  std::string name;
  std::string im_dir = "img1";
  double frame_rate = 0;
  int length = 0;
  int width = 0;
  int height = 0;
  std::string im_ext = ".jpg";
};

// Parses `folder/seqinfo.ini`. Throws InputError naming file, line and key.
SeqInfo read_seqinfo(const std::string& path);

// True when `folder` looks like a MOTChallenge sequence (has seqinfo.ini).
bool is_mot_sequence(const std::string& folder);

}  // namespace cuetrack
