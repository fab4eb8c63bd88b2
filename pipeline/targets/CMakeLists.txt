# Target state, below scoring and association: the Target and its history
# (target), Kalman motion (kalman), the median-flow single-object tracker the
# MDP follows a target with (optical_flow), and the box tests and IoU costs
# the lifecycles share (geometry).
add_library(cuetrack_targets STATIC
  geometry.cc
  kalman.cc
  optical_flow.cc
  target.cc
)
target_link_libraries(cuetrack_targets PUBLIC cuetrack_frame cuetrack_core Eigen3::Eigen opencv_core
  PRIVATE opencv_video opencv_imgproc)
