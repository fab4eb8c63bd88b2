#include "core/seqinfo.h"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace cuetrack {
namespace {

std::string_view trim(std::string_view s) {
  const char* ws = " \t\r";
  const auto first = s.find_first_not_of(ws);
  if (first == std::string_view::npos) return {};
  return s.substr(first, s.find_last_not_of(ws) - first + 1);
}

}  // namespace

SeqInfo parse_seqinfo(std::string_view text, const std::string& name) {
  SeqInfo info;
  int no = 0;
  auto fail = [&](const std::string& why) { throw InputError(name + ":" + std::to_string(no) + ": " + why); };
  // A finite number, the whole value (from_chars: no locale, no exceptions).
  auto number = [&](std::string_view key, std::string_view val) {
    double d = 0;
    const char* end = val.data() + val.size();
    auto [ptr, ec] = std::from_chars(val.data(), end, d);
    if (val.empty() || ec != std::errc() || ptr != end || !std::isfinite(d))
      fail("key '" + std::string(key) + "' is not a number: '" + std::string(val) + "'");
    return d;
  };
  // A count or a size in pixels: an integer that fits an int.
  auto count = [&](std::string_view key, std::string_view val) {
    const double d = number(key, val);
    if (d != std::floor(d) || d < 0 || d > 2147483647.0)
      fail("key '" + std::string(key) + "' must be an integer in 0..2147483647, got '" + std::string(val) + "'");
    return int(d);
  };
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos) nl = text.size();
    const std::string_view line = trim(text.substr(pos, nl - pos));
    pos = nl + 1;
    ++no;
    if (line.empty() || line[0] == '[' || line[0] == ';' || line[0] == '#') continue;
    const auto eq = line.find('=');
    if (eq == std::string_view::npos) fail("expected key=value");
    const std::string_view key = trim(line.substr(0, eq)), val = trim(line.substr(eq + 1));
    if (key == "name") info.name = val;
    else if (key == "imDir") info.im_dir = val;
    else if (key == "frameRate") {
      info.frame_rate = number(key, val);
      if (info.frame_rate < 0) fail("key 'frameRate' must be >= 0, got '" + std::string(val) + "'");
    }
    else if (key == "seqLength") info.length = count(key, val);
    else if (key == "imWidth") info.width = count(key, val);
    else if (key == "imHeight") info.height = count(key, val);
    else if (key == "imExt") info.im_ext = val;
  }
  return info;
}

SeqInfo read_seqinfo(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path + ": read error");
  SeqInfo info = parse_seqinfo(ss.str(), path);
  if (info.name.empty()) info.name = std::filesystem::path(path).parent_path().filename().string();
  return info;
}

bool is_mot_sequence(const std::string& folder) {
  std::error_code ec;
  return std::filesystem::is_regular_file(std::filesystem::path(folder) / "seqinfo.ini", ec);
}

}  // namespace cuetrack
