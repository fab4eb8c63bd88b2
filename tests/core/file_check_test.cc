// core/file_check: file_problem says why a file cannot be what a stage will load, without loading it.
#include "core/file_check.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

using namespace cuetrack;
namespace fs = std::filesystem;

TEST(FileProblem, NamesWhatIsWrongWithTheFile) {
  const fs::path dir = fs::temp_directory_path() / ("cuetrack-file-check-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  auto write = [&](const std::string& name, const std::string& bytes) {
    std::ofstream(dir / name, std::ios::binary) << bytes;
    return (dir / name).string();
  };
  const std::string missing = (dir / "none").string();
  EXPECT_EQ(file_problem(missing, FileKind::bytes), "cannot open '" + missing + "' (no such file)");
  EXPECT_EQ(file_problem(dir.string(), FileKind::bytes), "'" + dir.string() + "' is not a regular file");
  const std::string empty = write("empty", "");
  EXPECT_EQ(file_problem(empty, FileKind::bytes), "'" + empty + "' is empty");
  const std::string text = write("text", "[net]\n");
  EXPECT_EQ(file_problem(text, FileKind::bytes), "");
  EXPECT_EQ(file_problem(text, FileKind::onnx),
            "'" + text + "' is not an ONNX model (it does not start as a protobuf message)");
  EXPECT_EQ(file_problem(text, FileKind::ctw), "'" + text + "' is not a CTW1 weight file (bad magic)");
  EXPECT_EQ(file_problem(write("model.onnx", std::string("\x08\x07", 2)), FileKind::onnx), "");  // field 1, varint
  EXPECT_EQ(file_problem(write("w.ctw", "CTW1rest"), FileKind::ctw), "");
  EXPECT_EQ(file_problem(write("short.ctw", "CTW"), FileKind::ctw),
            "'" + (dir / "short.ctw").string() + "' is not a CTW1 weight file (bad magic)");
  fs::remove_all(dir);
}
