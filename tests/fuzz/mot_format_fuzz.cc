// Fuzzes the MOTChallenge text parser (det.txt, gt.txt, result files).
//
// Contract: parse_mot_text returns rows or throws InputError naming the file
// and line ("fuzz.txt:LINE: ..."); any other exception or a crash is a bug.
// Every returned row obeys the documented invariants (frame >= 1, 6..10
// columns, finite box with w, h >= 0, increasing line numbers), and a row
// written back with format_mot_result parses again to the same frame, id and
// box (to the 2 decimals the writer keeps).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "core/error.h"
#include "core/mot_format.h"
#include "tests/fuzz/fuzz_check.h"

using namespace cuetrack;

namespace {

// The writer rounds to 2 decimals; large values keep ~15 significant digits.
bool close(double a, double b) { return std::fabs(a - b) <= 0.0051 + 1e-12 * std::fabs(a); }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::vector<MotRow> rows;
  try {
    rows = parse_mot_text(text, "fuzz.txt");
  } catch (const InputError& e) {
    const std::string what = e.what();
    FUZZ_CHECK(what.rfind("fuzz.txt:", 0) == 0, "error does not name the file: %s", what.c_str());
    return 0;
  } catch (const std::exception& e) {
    fuzz::unexpected_exception(e.what());
  }
  int last_line = 0;
  for (const MotRow& r : rows) {
    FUZZ_CHECK(r.frame >= 1, "frame %d", r.frame);
    FUZZ_CHECK(r.columns >= 6 && r.columns <= 10, "columns %d", r.columns);
    FUZZ_CHECK(r.line > last_line, "line %d after %d", r.line, last_line);
    last_line = r.line;
    FUZZ_CHECK(std::isfinite(r.box.x) && std::isfinite(r.box.y) && std::isfinite(r.box.w) && std::isfinite(r.box.h),
               "non-finite box on line %d", r.line);
    FUZZ_CHECK(r.box.w >= 0 && r.box.h >= 0, "negative size on line %d", r.line);

    // Round trip through the result writer.
    const std::string line = format_mot_result(r.frame, r.id, r.box, r.conf);
    FUZZ_CHECK(line.find('\n') == std::string::npos, "writer produced a newline: %s", line.c_str());
    std::vector<MotRow> back;
    try {
      back = parse_mot_text(line, "roundtrip.txt");
    } catch (const InputError& e) {
      FUZZ_CHECK(false, "written line does not parse back: '%s': %s", line.c_str(), e.what());
    }
    FUZZ_CHECK(back.size() == 1, "written line gave %zu rows: %s", back.size(), line.c_str());
    const MotRow& b = back[0];
    FUZZ_CHECK(b.frame == r.frame && b.id == r.id, "frame/id changed: %s", line.c_str());
    FUZZ_CHECK(b.columns == 10, "written line has %d columns", b.columns);
    FUZZ_CHECK(close(b.box.x, r.box.x) && close(b.box.y, r.box.y) && close(b.box.w, r.box.w) &&
                   close(b.box.h, r.box.h),
               "box changed: %s", line.c_str());
  }
  return 0;
}
