# The shared app layer and the two binaries.
add_library(cuetrack_app STATIC app.cc daemon.cc fps_gauge.cc tracker_state.cc)
target_link_libraries(cuetrack_app PUBLIC cuetrack_config cuetrack_net cuetrack_http cuetrack_mqtt PRIVATE nlohmann_json::nlohmann_json spdlog::spdlog PkgConfig::SYSTEMD)

add_executable(cuetrack cuetrack_main.cc)
target_link_libraries(cuetrack PRIVATE cuetrack_app cuetrack_eval cuetrack_reid_eval spdlog::spdlog)

add_executable(cuetrackd cuetrackd_main.cc)
target_link_libraries(cuetrackd PRIVATE cuetrack_app spdlog::spdlog PkgConfig::SYSTEMD)

install(TARGETS cuetrack cuetrackd RUNTIME DESTINATION bin)
