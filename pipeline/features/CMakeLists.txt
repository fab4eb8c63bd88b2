add_library(cuetrack_features STATIC appearance.cc cnn_appearance.cc native_cnn.cc xnnpack_cnn.cc)
target_link_libraries(cuetrack_features PUBLIC cuetrack_frame PRIVATE opencv_imgproc opencv_dnn TBB::tbb onnx_proto xnnpack::xnnpack)
