#include "pipeline/nn/ctw.h"

#include <bit>
#include <cstring>
#include <fstream>
#include <iterator>

#include "core/error.h"

namespace cuetrack {
namespace {

static_assert(std::endian::native == std::endian::little, "CTW1 loader assumes a little-endian host");

class Reader {
 public:
  Reader(const std::string& path, const std::vector<char>& buf) : path_(path), buf_(buf) {}
  void read(void* dst, std::size_t n, const char* what) {
    if (n > buf_.size() - pos_)
      throw InputError(path_ + ": truncated file (reading " + what + " at byte " + std::to_string(pos_) + ")");
    std::memcpy(dst, buf_.data() + pos_, n);
    pos_ += n;
  }
  std::uint32_t u32(const char* what) {
    std::uint32_t v;
    read(&v, 4, what);
    return v;
  }
  std::size_t left() const { return buf_.size() - pos_; }

 private:
  const std::string& path_;
  const std::vector<char>& buf_;
  std::size_t pos_ = 0;
};

}  // namespace

std::string shape_string(const std::vector<std::uint32_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

CtwFile CtwFile::load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": cannot open model file");
  std::vector<char> buf((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (f.bad()) throw InputError(path + ": read error");
  CtwFile out;
  out.path_ = path;
  Reader r(path, buf);
  char magic[4];
  r.read(magic, 4, "magic");
  if (std::memcmp(magic, "CTW1", 4) != 0) throw InputError(path + ": not a CTW1 file (bad magic)");
  const std::uint32_t version = r.u32("version");
  if (version != 1) throw InputError(path + ": unsupported CTW1 version " + std::to_string(version));
  const std::uint32_t count = r.u32("tensor count");
  if (count > 100000) throw InputError(path + ": absurd tensor count " + std::to_string(count));
  out.tensors_.reserve(count);
  for (std::uint32_t k = 0; k < count; ++k) {
    CtwTensor t;
    const std::uint32_t nlen = r.u32("name length");
    if (nlen > 4096 || nlen > r.left())
      throw InputError(path + ": tensor #" + std::to_string(k) + ": bad name length " + std::to_string(nlen));
    t.name.resize(nlen);
    r.read(t.name.data(), nlen, "tensor name");
    const std::string where = path + ": tensor '" + t.name + "'";
    const std::uint32_t ndim = r.u32("ndim");
    if (ndim > 8) throw InputError(where + ": bad number of axes " + std::to_string(ndim));
    t.shape.resize(ndim);
    std::uint64_t n = 1;
    for (auto& d : t.shape) {
      d = r.u32("shape");
      n *= d;
      if (n > (std::uint64_t(1) << 31)) throw InputError(where + ": absurd size");
    }
    if (n * 4 > r.left())
      throw InputError(where + ": truncated data (" + std::to_string(n) + " floats of shape " + shape_string(t.shape) +
                       ", " + std::to_string(r.left()) + " bytes left)");
    t.data.resize(std::size_t(n));
    r.read(t.data.data(), std::size_t(n) * 4, "tensor data");
    for (const auto& o : out.tensors_)
      if (o.name == t.name) throw InputError(where + ": duplicate tensor name");
    out.tensors_.push_back(std::move(t));
  }
  if (r.left() != 0) throw InputError(path + ": " + std::to_string(r.left()) + " trailing bytes after the last tensor");
  return out;
}

const CtwTensor* CtwFile::find(const std::string& name) const {
  for (const auto& t : tensors_)
    if (t.name == name) return &t;
  return nullptr;
}

const CtwTensor& CtwFile::get_ndim(const std::string& name, std::size_t ndim) const {
  const CtwTensor* t = find(name);
  if (!t) throw InputError(path_ + ": tensor '" + name + "' is missing");
  if (t->shape.size() != ndim)
    throw InputError(path_ + ": tensor '" + name + "': expected " + std::to_string(ndim) + " axes, got shape " +
                     shape_string(t->shape));
  return *t;
}

const CtwTensor& CtwFile::get(const std::string& name, const std::vector<std::uint32_t>& shape) const {
  const CtwTensor& t = get_ndim(name, shape.size());
  for (std::size_t i = 0; i < shape.size(); ++i)
    if (shape[i] != 0 && shape[i] != t.shape[i]) {
      std::string want = "[";
      for (std::size_t j = 0; j < shape.size(); ++j)
        want += (j ? ", " : "") + (shape[j] ? std::to_string(shape[j]) : std::string("*"));
      throw InputError(path_ + ": tensor '" + name + "': expected shape " + want + "], got " + shape_string(t.shape));
    }
  return t;
}

void CtwFile::save(const std::string& path, const std::vector<CtwTensor>& tensors) {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": cannot write");
  auto u32 = [&](std::uint32_t v) { f.write(reinterpret_cast<const char*>(&v), 4); };
  f.write("CTW1", 4);
  u32(1);
  u32(std::uint32_t(tensors.size()));
  for (const auto& t : tensors) {
    u32(std::uint32_t(t.name.size()));
    f.write(t.name.data(), std::streamsize(t.name.size()));
    u32(std::uint32_t(t.shape.size()));
    for (auto d : t.shape) u32(d);
    f.write(reinterpret_cast<const char*>(t.data.data()), std::streamsize(t.data.size() * 4));
  }
  if (!f) throw InputError(path + ": write error");
}

}  // namespace cuetrack
