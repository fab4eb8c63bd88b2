add_library(cuetrack_core STATIC
  box.cc
  clock.cc
  file_check.cc
  hungarian.cc
  mot_format.cc
  seqinfo.cc
)
target_link_libraries(cuetrack_core PUBLIC Threads::Threads)
