// `cuetrack eval`: scores tracker results against MOTChallenge ground truth.
// The CLI parses its flags into EvalOptions and calls run_eval; everything
// else (file discovery, rules, table and JSON output) lives here.
#pragma once

#include <iosfwd>
#include <string>

namespace cuetrack {

struct EvalOptions {
  // Either a gt file and a result file, or a gt root (SEQ/gt/gt.txt, or
  // SEQ/gt.txt, under it, SEQ being every sub-folder that has one; or the
  // root is itself one SEQ folder) and a folder of SEQ.txt result files.
  // A sequence without its result file is an error.
  std::string gt;
  std::string res;
  bool json = false;       // machine-readable JSON instead of the table
  std::string rules = "auto";  // auto|mot15|mot17|mot20 (see eval/metrics.h)
};

// Returns the process exit code: 0 when scored (results on `out`), 1 on bad
// input, with one clear line on `err` naming the file (and line) at fault.
int run_eval(const EvalOptions& opt, std::ostream& out, std::ostream& err);

}  // namespace cuetrack
