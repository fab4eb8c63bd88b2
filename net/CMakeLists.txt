# The track stream: message encoding, the TCP server, the sink that feeds it
# (stream_sink) and `cuetrack watch`.
# Boost.Asio and nlohmann_json stay inside the .cc files (pimpl headers), so
# including net/*.h costs nothing heavy.
find_package(Boost 1.74 REQUIRED)
add_library(cuetrack_net STATIC
  messages.cc
  stream_sink.cc
  track_server.cc
  watch.cc
)
target_link_libraries(cuetrack_net
  PUBLIC cuetrack_output cuetrack_frame cuetrack_core Threads::Threads
  PRIVATE Boost::headers nlohmann_json::nlohmann_json)

# The HTTP port (docs/http.md): /metrics, /healthz, /api/sources and the live
# viewer (net/viewer/, embedded at build time so the daemon needs no files).
# http_server: transport, routing and sessions (Boost.Beast stays inside
# the .cc, pimpl header); viewer_sink: the per-feed sink that feeds the
# viewer; jpeg_encoder: the encoder thread that turns its frames into
# viewer messages.
set(_viewer ${CMAKE_CURRENT_SOURCE_DIR}/viewer)
set(CUETRACK_VIEWER_FILES ${_viewer}/index.html ${_viewer}/viewer.js ${_viewer}/viewer.css)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/http_viewer_assets.cc
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/http_viewer_assets.cc
          "-DASSETS=/|${_viewer}/index.html,/index.html|${_viewer}/index.html,/viewer.js|${_viewer}/viewer.js,/viewer.css|${_viewer}/viewer.css"
          -P ${_viewer}/embed.cmake
  DEPENDS ${CUETRACK_VIEWER_FILES} ${_viewer}/embed.cmake
  COMMENT "Embedding the viewer page"
  VERBATIM)
add_library(cuetrack_http STATIC
  http_server.cc
  http_endpoints.cc
  jpeg_encoder.cc
  viewer_sink.cc
  ${CMAKE_CURRENT_BINARY_DIR}/http_viewer_assets.cc)
target_link_libraries(cuetrack_http
  PUBLIC cuetrack_net cuetrack_output cuetrack_frame cuetrack_core Threads::Threads
  PRIVATE Boost::headers nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc)

# MQTT output (docs/mqtt.md): per-frame tracks, track events and per-source
# state published to a broker. libmosquitto stays inside mqtt_publisher.cc.
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET GLOBAL libmosquitto)
add_library(cuetrack_mqtt STATIC
  mqtt_publisher.cc
)
target_link_libraries(cuetrack_mqtt
  PUBLIC cuetrack_net cuetrack_frame cuetrack_core Threads::Threads
  PRIVATE PkgConfig::MOSQUITTO nlohmann_json::nlohmann_json)
