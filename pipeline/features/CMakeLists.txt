add_library(cuetrack_features STATIC appearance.cc cnn_appearance.cc)
target_link_libraries(cuetrack_features PUBLIC cuetrack_frame PRIVATE cuetrack_nn opencv_imgproc opencv_dnn TBB::tbb)
