# Scoring stage: target history, Kalman motion, the Similarity seam, the
# hand-crafted baseline similarity and the learned (paper) similarity: the
# networks (learned_model, on pipeline/nn's layers) and the Similarity that
# runs them (learned_similarity).
add_library(cuetrack_scoring STATIC
  kalman.cc
  similarity.cc
  target.cc
  learned_model.cc
  learned_similarity.cc
)
target_link_libraries(cuetrack_scoring PUBLIC cuetrack_nn cuetrack_core cuetrack_frame Eigen3::Eigen TBB::tbb)
