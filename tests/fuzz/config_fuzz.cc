// Fuzzes the YAML config loader (config/config.h: parse_config, the same
// path load_config and `cuetrackd --check-config` take after reading the file).
//
// Contract: parse_config returns a Config or throws InputError whose message
// starts with the file name ("fuzz.yaml:3: tracker.baseline.max_age: ..." or
// "fuzz.yaml:LINE: YAML syntax error"); any other exception (a yaml-cpp
// exception escaping, std::bad_alloc, ...) or a crash is a bug. A Config that
// loads has at least one feed, and `feeds:` entries have unique, non-empty
// names and URIs.
//
// The loader opens model files named in the config (features.model with
// kind: cnn). The fuzzer runs in an empty temporary directory so relative
// paths find nothing, and skips inputs naming /dev/, /proc/ or /sys/ (an
// endless "model" file is an out-of-memory of the fuzzer, not a parser bug).
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>

#include "config/config.h"
#include "core/error.h"
#include "tests/fuzz/fuzz_check.h"

using namespace cuetrack;

namespace {
char g_dir[] = "/tmp/cuetrack_config_fuzz.XXXXXX";
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (!mkdtemp(g_dir) || chdir(g_dir) != 0) {
    std::perror("config_fuzz: cannot make a temporary directory");
    std::abort();
  }
  std::atexit([] { rmdir(g_dir); });  // stays empty: the loader only reads
  setenv("CUETRACK_MODELS_DIR", (std::string(g_dir) + "/none/models").c_str(), 1);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string yaml(reinterpret_cast<const char*>(data), size);
  for (const char* device : {"/dev/", "/proc/", "/sys/"})
    if (yaml.find(device) != std::string::npos) return -1;  // not added to the corpus
  Config cfg;
  try {
    cfg = parse_config(yaml, "fuzz.yaml");
  } catch (const InputError& e) {
    const std::string what = e.what();
    FUZZ_CHECK(what.rfind("fuzz.yaml:", 0) == 0, "error does not name the file: %s", what.c_str());
    return 0;
  } catch (const std::exception& e) {
    fuzz::unexpected_exception(e.what());
  }
  FUZZ_CHECK(!cfg.all_feeds().empty(), "a loaded config has no feed");
  std::set<std::string> names;
  for (const FeedConfig& f : cfg.feeds) {
    FUZZ_CHECK(!f.source.name.empty() && !f.source.uri.empty(), "a feed without name or uri");
    FUZZ_CHECK(names.insert(f.source.name).second, "duplicate feed name %s", f.source.name.c_str());
  }
  return 0;
}
