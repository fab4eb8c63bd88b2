// ThreadSanitizer builds only (pipeline/CMakeLists.txt links this object
// into every binary that links cuetrack_frame, i.e. every one that uses
// OpenCV through us): OpenCV's own parallel_for_ runs on its own oneTBB
// arena inside uninstrumented libopencv_*, handing buffers between its
// threads where TSan cannot see it. scripts/sanitizers.sh sets
// OPENCV_FOR_THREADS_NUM=1 for the TSan run, but OpenCV 4.6 built on oneTBB
// reads that variable only when cv::setNumThreads(-1) is called (its arena
// starts with one thread per core otherwise), so do that at start-up: the
// variable then decides, and without it OpenCV keeps its default.
#include <opencv2/core/utility.hpp>

namespace {
const bool kOpenCvThreadsFromEnvironment = [] {
  cv::setNumThreads(-1);
  return true;
}();
}  // namespace
