// Fuzzes the tracker snapshot reader (pipeline/association/tracker_snapshot.h:
// decode_snapshot, what a daemon reads from its state directory at start).
//
// Contract: decode_snapshot returns a snapshot or throws InputError whose
// message starts with the file name; anything else (another exception, a
// crash, a read past the input, a huge allocation) is a bug. A decoded
// snapshot re-encodes to the same bytes, and restores into the baseline and
// the MDP tracker or is refused by them with an InputError.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "core/error.h"
#include "pipeline/association/tracker.h"
#include "pipeline/association/tracker_snapshot.h"
#include "tests/fuzz/fuzz_check.h"

using namespace cuetrack;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  TrackerSnapshot s;
  try {
    s = decode_snapshot(in, "fuzz.snapshot");
    FUZZ_CHECK(s.next_id >= 1);
    for (const TargetSnapshot& t : s.targets) FUZZ_CHECK(t.id >= 1 && t.id < s.next_id);
    FUZZ_CHECK(encode_snapshot(s) == in);
  } catch (const InputError& e) {
    FUZZ_CHECK(std::string_view(e.what()).rfind("fuzz.snapshot: ", 0) == 0, "message: %s", e.what());
    return 0;
  } catch (const std::exception& e) {
    cuetrack::fuzz::unexpected_exception(e.what());
  }
  // What decodes is restored into both trackers (as the daemon does at start):
  // taken, or refused with an InputError; the id counters never go back.
  for (const char* lifecycle : {"baseline", "mdp"}) {
    TrackerConfig cfg;
    cfg.lifecycle = lifecycle;
    const auto tracker = make_tracker(cfg);
    try {
      tracker->restore(s);
      const TrackerSnapshot back = tracker->snapshot();
      FUZZ_CHECK(back.targets.size() == s.targets.size());
      FUZZ_CHECK(back.next_public_id >= s.next_public_id && back.next_id >= s.next_id);
    } catch (const InputError&) {
      const TrackerSnapshot back = tracker->snapshot();  // all or nothing
      FUZZ_CHECK(back.targets.empty() && back.frames_seen == 0);
    } catch (const std::exception& e) {
      cuetrack::fuzz::unexpected_exception(e.what());
    }
  }
  return 0;
}
