#include "pipeline/output/mot_result_writer.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "core/error.h"
#include "core/mot_format.h"

namespace cuetrack {

MotResultWriter::MotResultWriter(const std::string& path) : path_(path) {
  std::error_code ec;
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  out_.open(path, std::ios::trunc);
  if (!out_) throw InputError(path + ": cannot create results file: " + std::strerror(errno));
}

void MotResultWriter::consume(const FramePacket& p) {
  for (const TrackOutput& t : p.tracks) {
    if (t.state != TrackState::Tracked) continue;
    line_ = format_mot_result(p.frame, t.id, t.box, t.score);
    line_ += '\n';
    out_.write(line_.data(), std::streamsize(line_.size()));
    ++rows_;
  }
  out_.flush();
  // A full disk or a vanished file is an error the operator must see, not a silent loss.
  if (!out_) throw std::runtime_error(path_ + ": write failed (disk full?)");
}

void MotResultWriter::finish(const std::string&, int, int, const std::vector<TrackEnd>&) {
  out_.flush();
  if (!out_) throw std::runtime_error(path_ + ": write failed (disk full?)");
}

}  // namespace cuetrack
