// Scratch folders and files for tests that read from disk: one folder per
// suite and process under the system's temporary directory.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace testing_util {

// An empty folder <tmp>/cuetrack_<suite>_<pid>/<name> (emptied when it exists).
inline std::filesystem::path scratch_dir(const std::string& suite, const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path d = fs::temp_directory_path() / ("cuetrack_" + suite + "_" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Writes `bytes` to dir/name as they are; returns the file's path.
inline std::string write_file(const std::filesystem::path& dir, const std::string& name, const std::string& bytes) {
  std::ofstream(dir / name, std::ios::binary) << bytes;
  return (dir / name).string();
}

}  // namespace testing_util
