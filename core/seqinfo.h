// MOTChallenge sequence folders: seqinfo.ini and the img1/ det/ gt/ layout.
#pragma once

#include <optional>
#include <string>
#include <string_view>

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

// Parses the text of a seqinfo.ini; `name` prefixes error messages
// ("name:line: key 'imWidth' ..."). Numbers must be finite; seqLength,
// imWidth and imHeight integers in 0..2^31-1, frameRate >= 0 (0 and absent
// mean unknown). Unknown keys and [sections] are ignored. Throws InputError.
SeqInfo parse_seqinfo(std::string_view text, const std::string& name);

// Reads and parses `folder/seqinfo.ini`; a missing `name` key defaults to the
// folder's name. Throws InputError naming file, line and key.
SeqInfo read_seqinfo(const std::string& path);

// True when `folder` looks like a MOTChallenge sequence (has seqinfo.ini).
bool is_mot_sequence(const std::string& folder);

}  // namespace cuetrack
