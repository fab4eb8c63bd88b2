add_library(cuetrack_output STATIC sink.cc)
target_link_libraries(cuetrack_output PUBLIC cuetrack_frame)
