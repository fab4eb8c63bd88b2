// Error types shared by every input path: a message that names the file,
// line or key at fault, so that bad input never ends in a crash.
#pragma once

#include <stdexcept>
#include <string>

namespace cuetrack {

// Bad user input: a missing file, a malformed line, a bad config value.
// what() is the whole message shown to the user ("det.txt:12: ...").
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace cuetrack
