add_library(cuetrack_config STATIC config.cc)
target_link_libraries(cuetrack_config
  PUBLIC cuetrack_pipeline cuetrack_net cuetrack_http cuetrack_mqtt
  PRIVATE yaml-cpp)
