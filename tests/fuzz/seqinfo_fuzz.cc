// Fuzzes the seqinfo.ini parser (MOTChallenge sequence folders).
//
// Contract: parse_seqinfo returns a SeqInfo or throws InputError naming the
// file and line ("fuzz.ini:LINE: ..."); any other exception, a crash or UB
// (e.g. a huge number cast to int) is a bug. A returned SeqInfo has a finite
// frame rate >= 0 and non-negative length and size.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "core/error.h"
#include "core/seqinfo.h"
#include "tests/fuzz/fuzz_check.h"

using namespace cuetrack;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  SeqInfo info;
  try {
    info = parse_seqinfo(text, "fuzz.ini");
  } catch (const InputError& e) {
    const std::string what = e.what();
    FUZZ_CHECK(what.rfind("fuzz.ini:", 0) == 0, "error does not name the file: %s", what.c_str());
    return 0;
  } catch (const std::exception& e) {
    fuzz::unexpected_exception(e.what());
  }
  FUZZ_CHECK(std::isfinite(info.frame_rate) && info.frame_rate >= 0, "frame rate %g", info.frame_rate);
  FUZZ_CHECK(info.length >= 0 && info.width >= 0 && info.height >= 0, "length %d size %dx%d", info.length,
             info.width, info.height);
  return 0;
}
