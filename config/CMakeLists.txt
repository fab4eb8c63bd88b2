add_library(cuetrack_config STATIC config.cc)
target_link_libraries(cuetrack_config
  PUBLIC cuetrack_pipeline cuetrack_net cuetrack_http cuetrack_mqtt
  PRIVATE yaml-cpp)
# Where relative model paths are looked up (see resolve_model_paths).
include(GNUInstallDirs)
target_compile_definitions(cuetrack_config PRIVATE
  CUETRACK_INSTALL_DATA_DIR="${CMAKE_INSTALL_FULL_DATADIR}/cuetrack"
  CUETRACK_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
