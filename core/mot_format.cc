#include "core/mot_format.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace cuetrack {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

[[noreturn]] void fail(const std::string& name, int line, const std::string& why) {
  throw InputError(name + ":" + std::to_string(line) + ": " + why);
}

double to_number(std::string_view field, const std::string& name, int line, int col) {
  field = trim(field);
  double v = 0;
  const char* end = field.data() + field.size();
  auto [ptr, ec] = std::from_chars(field.data(), end, v);
  if (field.empty() || ec != std::errc() || ptr != end)
    fail(name, line, "column " + std::to_string(col) + " is not a number: '" + std::string(field) + "'");
  return v;
}

int to_integral(double v, const char* what, const std::string& name, int line) {
  if (!std::isfinite(v) || v != std::floor(v) || std::fabs(v) > 2e9)
    fail(name, line, std::string(what) + " must be an integer, got " + std::to_string(v));
  return int(v);
}

}  // namespace

std::vector<MotRow> parse_mot_text(std::string_view text, const std::string& name) {
  std::vector<MotRow> rows;
  int line_no = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos) nl = text.size();
    std::string_view line = trim(text.substr(pos, nl - pos));
    ++line_no;
    pos = nl + 1;
    if (line.empty() || line.front() == '#') continue;

    double v[10];
    int n = 0;
    std::size_t start = 0;
    while (true) {
      std::size_t comma = line.find(',', start);
      std::string_view field = line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
      if (n == 10) fail(name, line_no, "more than 10 columns");
      v[n] = to_number(field, name, line_no, n + 1);
      ++n;
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (n < 6) fail(name, line_no, "expected at least 6 columns (frame,id,left,top,width,height), got " + std::to_string(n));

    MotRow r;
    r.line = line_no;
    r.columns = n;
    r.frame = to_integral(v[0], "frame", name, line_no);
    if (r.frame < 1) fail(name, line_no, "frame must be >= 1, got " + std::to_string(r.frame));
    r.id = to_integral(v[1], "id", name, line_no);
    r.box = Box{v[2], v[3], v[4], v[5]};
    for (int i = 2; i < 6; ++i)
      if (!std::isfinite(v[i])) fail(name, line_no, "box values must be finite");
    if (r.box.w < 0 || r.box.h < 0) fail(name, line_no, "width and height must not be negative");
    if (n > 6) r.conf = v[6];
    if (n > 7) r.c8 = v[7];
    if (n > 8) r.c9 = v[8];
    if (n > 9) r.c10 = v[9];
    rows.push_back(r);
    if (nl == text.size()) break;
  }
  return rows;
}

std::vector<MotRow> read_mot_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path + ": read error");
  return parse_mot_text(ss.str(), path);
}

std::string format_mot_result(int frame, int id, const Box& b, double conf) {
  // Sized by a first pass: "%.2f" of a huge coordinate (a det.txt may carry
  // 1e300) is hundreds of digits, which a fixed buffer would cut short.
  const char* fmt = "%d,%d,%.2f,%.2f,%.2f,%.2f,%.4g,-1,-1,-1";
  const int n = std::snprintf(nullptr, 0, fmt, frame, id, b.x, b.y, b.w, b.h, conf);
  std::string out(std::size_t(n > 0 ? n : 0), '\0');
  std::snprintf(out.data(), out.size() + 1, fmt, frame, id, b.x, b.y, b.w, b.h, conf);
  return out;
}

}  // namespace cuetrack
