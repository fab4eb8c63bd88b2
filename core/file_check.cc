#include "core/file_check.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace cuetrack {

std::string file_problem(const std::string& path, FileKind kind) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) return "cannot open '" + path + "' (no such file)";
  if (!fs::is_regular_file(st)) return "'" + path + "' is not a regular file";
  std::ifstream f(path, std::ios::binary);
  if (!f) return "cannot open '" + path + "' (" + std::strerror(errno) + ")";
  char head[4] = {};
  f.read(head, sizeof head);
  const std::streamsize n = f.gcount();
  if (n == 0) return "'" + path + "' is empty";
  if (kind == FileKind::onnx) {
    // A protobuf field tag: wire type varint (0) or length-delimited (2), field number not 0.
    const auto b = static_cast<unsigned char>(head[0]);
    if (((b & 7) != 0 && (b & 7) != 2) || (b & 0xf8) == 0)
      return "'" + path + "' is not an ONNX model (it does not start as a protobuf message)";
  } else if (kind == FileKind::ctw) {
    if (n < 4 || std::memcmp(head, "CTW1", 4) != 0) return "'" + path + "' is not a CTW1 weight file (bad magic)";
  }
  return "";
}

}  // namespace cuetrack
