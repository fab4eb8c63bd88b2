# Scoring stage: the Similarity seam, the hand-crafted baseline similarity
# and the learned (paper) similarity: the networks (learned_model, on
# pipeline/nn's layers) and the Similarity that runs them (learned_similarity).
# Targets and their motion come from pipeline/targets.
add_library(cuetrack_scoring STATIC
  similarity.cc
  learned_model.cc
  learned_similarity.cc
)
target_link_libraries(cuetrack_scoring PUBLIC cuetrack_targets cuetrack_nn cuetrack_core cuetrack_frame Eigen3::Eigen TBB::tbb)
