# Scoring stage: target history, Kalman motion, the Similarity seam, the
# hand-crafted baseline similarity and the learned (paper) similarity:
# CTW1 weights (ctw), float LSTM/FC inference (lstm), the networks
# (learned_model) and the Similarity that runs them (learned_similarity).
add_library(cuetrack_scoring STATIC
  kalman.cc
  similarity.cc
  target.cc
  ctw.cc
  lstm.cc
  learned_model.cc
  learned_similarity.cc
)
target_link_libraries(cuetrack_scoring PUBLIC cuetrack_core cuetrack_frame Eigen3::Eigen TBB::tbb)
