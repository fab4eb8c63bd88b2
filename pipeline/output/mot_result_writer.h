// The MOTChallenge results file sink (`output.mot_file`, `cuetrack track --out`).
#pragma once

#include <cstddef>
#include <fstream>
#include <string>
#include <vector>

#include "pipeline/output/sink.h"

namespace cuetrack {

// MOTChallenge result file: one line per Tracked target per frame,
// `frame,id,left,top,width,height,conf,-1,-1,-1`. Each frame is flushed as
// it is written, so a stop or crash keeps every processed frame.
class MotResultWriter final : public FrameSink {
 public:
  // Throws InputError naming the path when it cannot be created.
  explicit MotResultWriter(const std::string& path);
  void consume(const FramePacket& p) override;
  void finish(const std::string&, int, int, const std::vector<TrackEnd>&) override;
  std::size_t rows_written() const { return rows_; }

 private:
  std::string path_;
  std::ofstream out_;
  std::size_t rows_ = 0;
  std::string line_;
};

}  // namespace cuetrack
