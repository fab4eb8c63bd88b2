// Whether a file a stage will load is worth loading, checked without loading
// it: config validation runs it for every file a feed names (features.model,
// the learned model, Darknet's two files), and the Darknet detector before it
// hands its files to cv::dnn, so both say the same thing.
#pragma once

#include <string>

namespace cuetrack {

// What the file must look like.
enum class FileKind {
  onnx,   // an ONNX model: a protobuf message (ModelProto), so its first byte is a field tag
  ctw,    // a CTW1 weight file (pipeline/nn/ctw.h): "CTW1" first
  bytes,  // anything not empty (a Darknet .cfg or .weights)
};

// Why `path` cannot be what `kind` says, or "" when it can: it must be a regular file this process can
// read, not empty, and start the way its kind does ("cannot open 'a.cfg' (no such file)", "'d' is not a
// regular file", "'m.onnx' is empty"). Reads at most four bytes.
std::string file_problem(const std::string& path, FileKind kind);

}  // namespace cuetrack
