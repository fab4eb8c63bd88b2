// Scratch folders and synthetic MOTChallenge sequences for the tests that
// run feeds end to end (tests/daemon/, tests/integration/) or read MOTChallenge
// folders (tests/pipeline/capture/).
#pragma once

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace testing_util {

// An empty folder <tmp>/cuetrack_<suite>_<pid>/<name> (emptied when it exists).
inline std::filesystem::path scratch_dir(const std::string& suite, const std::string& name) {
  namespace fs = std::filesystem;
  const fs::path d = fs::temp_directory_path() / ("cuetrack_" + suite + "_" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A MOTChallenge sequence of `n` synthetic 320x240 frames at `fps` (two
// boxes walking right, drawn on grey) with its det.txt; frames are JPEGs in
// img1/ when `images`, else the sequence runs on its detections alone.
inline void write_mot_sequence(const std::filesystem::path& dir, int n, int fps, bool images) {
  namespace fs = std::filesystem;
  fs::create_directories(dir / "det");
  std::ofstream(dir / "seqinfo.ini") << "[Sequence]\nname=" << dir.filename().string() << "\nimDir=img1\nframeRate="
                                     << fps << "\nseqLength=" << n << "\nimWidth=320\nimHeight=240\nimExt=.jpg\n";
  std::ofstream det(dir / "det" / "det.txt");
  if (images) fs::create_directories(dir / "img1");
  for (int f = 1; f <= n; ++f) {
    cv::Mat img(240, 320, CV_8UC3, cv::Scalar(90, 90, 90));
    for (int k = 0; k < 2; ++k) {
      const int x = 10 + (f * 2 + k * 120) % 260, y = 60 + k * 40;
      det << f << ",-1," << x << "," << y << ",30,80,0.9,-1,-1,-1\n";
      cv::rectangle(img, cv::Rect(x, y, 30, 80), k ? cv::Scalar(0, 0, 200) : cv::Scalar(200, 0, 0), cv::FILLED);
    }
    if (images) {
      char name[32];
      std::snprintf(name, sizeof name, "%06d.jpg", f);
      cv::imwrite((dir / "img1" / name).string(), img);
    }
  }
}

}  // namespace testing_util
