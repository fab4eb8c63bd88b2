# Scoring stage: target history, Kalman motion, the Similarity seam and the
# hand-crafted baseline similarity.
add_library(cuetrack_scoring STATIC
  kalman.cc
  similarity.cc
)
target_link_libraries(cuetrack_scoring PUBLIC cuetrack_core cuetrack_frame Eigen3::Eigen)
