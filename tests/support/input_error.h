// The message of the InputError a call throws, for tests that check what a
// bad file or value is told; kNoInputError when it throws none (so a check
// that the message names something fails when nothing is thrown).
#pragma once

#include <functional>
#include <string>

#include "core/error.h"

namespace cuetrack::testing {

inline constexpr char kNoInputError[] = "(no InputError)";

inline std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return kNoInputError;
}

}  // namespace cuetrack::testing
