// Fuzzes the tracker snapshot reader (pipeline/association/tracker_snapshot.h:
// decode_snapshot, what a daemon reads from its state directory at start).
//
// Contract: decode_snapshot returns a snapshot or throws InputError whose
// message starts with the file name; anything else (another exception, a
// crash, a read past the input, a huge allocation) is a bug. A decoded
// snapshot re-encodes to the same bytes.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "core/error.h"
#include "pipeline/association/tracker_snapshot.h"
#include "tests/fuzz/fuzz_check.h"

using namespace cuetrack;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  try {
    const TrackerSnapshot s = decode_snapshot(in, "fuzz.snapshot");
    FUZZ_CHECK(s.next_id >= 1);
    for (const TargetSnapshot& t : s.targets) FUZZ_CHECK(t.id >= 1 && t.id < s.next_id);
    FUZZ_CHECK(encode_snapshot(s) == in);
  } catch (const InputError& e) {
    FUZZ_CHECK(std::string_view(e.what()).rfind("fuzz.snapshot: ", 0) == 0, "message: %s", e.what());
  } catch (const std::exception& e) {
    cuetrack::fuzz::unexpected_exception(e.what());
  }
  return 0;
}
