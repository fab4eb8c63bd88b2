add_library(cuetrack_capture STATIC source.cc reconnect.cc v4l2_device.cc v4l2_source.cc v4l2_sim.cc)
target_link_libraries(cuetrack_capture PUBLIC cuetrack_frame PRIVATE opencv_videoio opencv_imgcodecs opencv_imgproc)
