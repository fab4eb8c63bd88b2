// CTW1: the flat little-endian tensor file that training/ exports (format in
// training/common.py and docs/training.md):
//   "CTW1", uint32 version = 1, uint32 count,
//   count x { uint32 name_len, name, uint32 ndim, uint32 shape[ndim], float32 data[prod(shape)] }
// Every defect of a file (missing, truncated, bad magic, absurd sizes, a
// missing tensor or a wrong shape) throws InputError naming the file and,
// where it applies, the tensor.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace cuetrack {

struct CtwTensor {
  std::string name;
  std::vector<std::uint32_t> shape;
  std::vector<float> data;  // row-major (C order)
  std::size_t dim(std::size_t i) const { return i < shape.size() ? shape[i] : 0; }
};

class CtwFile {
 public:
  // Reads the whole file. Throws InputError "<path>: ..." on any defect.
  static CtwFile load(const std::string& path);

  const std::string& path() const { return path_; }
  const std::vector<CtwTensor>& tensors() const { return tensors_; }
  bool has(const std::string& name) const { return find(name) != nullptr; }
  const CtwTensor* find(const std::string& name) const;
  // The tensor, which must exist and have exactly `shape`; a 0 in `shape`
  // accepts any size on that axis. Throws InputError "<path>: tensor '<name>': ...".
  const CtwTensor& get(const std::string& name, const std::vector<std::uint32_t>& shape) const;
  // The tensor with `ndim` axes, any sizes.
  const CtwTensor& get_ndim(const std::string& name, std::size_t ndim) const;

  // For tests and tools: writes `tensors` as a CTW1 file (throws InputError on I/O failure).
  static void save(const std::string& path, const std::vector<CtwTensor>& tensors);

 private:
  std::string path_;
  std::vector<CtwTensor> tensors_;
};

std::string shape_string(const std::vector<std::uint32_t>& shape);

}  // namespace cuetrack
