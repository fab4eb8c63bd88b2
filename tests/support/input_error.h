// The message of the InputError a call throws, for tests that check what a
// bad file or value is told; "(no InputError)" when it throws none.
#pragma once

#include <functional>
#include <string>

#include "core/error.h"

namespace cuetrack::testing {

inline std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

}  // namespace cuetrack::testing
