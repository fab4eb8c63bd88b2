#include "core/seqinfo.h"

#include <filesystem>
#include <fstream>

#include "core/error.h"

namespace cuetrack {
namespace {

std::string trim(std::string s) {
  const char* ws = " \t\r";
  s.erase(0, s.find_first_not_of(ws));
  s.erase(s.find_last_not_of(ws) + 1);
  return s;
}

}  // namespace

SeqInfo read_seqinfo(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  SeqInfo info;
  std::string line;
  int no = 0;
  auto number = [&](const std::string& key, const std::string& val) {
    try {
      std::size_t used = 0;
      double d = std::stod(val, &used);
      if (used != val.size()) throw std::invalid_argument(val);
      return d;
    } catch (const std::exception&) {
      throw InputError(path + ":" + std::to_string(no) + ": key '" + key + "' is not a number: '" + val + "'");
    }
  };
  while (std::getline(in, line)) {
    ++no;
    line = trim(line);
    if (line.empty() || line[0] == '[' || line[0] == ';' || line[0] == '#') continue;
    auto eq = line.find('=');
    if (eq == std::string::npos) throw InputError(path + ":" + std::to_string(no) + ": expected key=value");
    std::string key = trim(line.substr(0, eq)), val = trim(line.substr(eq + 1));
    if (key == "name") info.name = val;
    else if (key == "imDir") info.im_dir = val;
    else if (key == "frameRate") info.frame_rate = number(key, val);
    else if (key == "seqLength") info.length = int(number(key, val));
    else if (key == "imWidth") info.width = int(number(key, val));
    else if (key == "imHeight") info.height = int(number(key, val));
    else if (key == "imExt") info.im_ext = val;
  }
  if (info.name.empty()) info.name = std::filesystem::path(path).parent_path().filename().string();
  return info;
}

bool is_mot_sequence(const std::string& folder) {
  std::error_code ec;
  return std::filesystem::is_regular_file(std::filesystem::path(folder) / "seqinfo.ini", ec);
}

}  // namespace cuetrack
