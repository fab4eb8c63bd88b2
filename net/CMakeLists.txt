# The track stream: message encoding, the TCP server and `cuetrack watch`.
# Boost.Asio and nlohmann_json stay inside the .cc files (pimpl headers), so
# including net/*.h costs nothing heavy.
find_package(Boost 1.74 REQUIRED)
add_library(cuetrack_net STATIC
  messages.cc
  track_server.cc
  watch.cc
)
target_link_libraries(cuetrack_net
  PUBLIC cuetrack_frame cuetrack_core Threads::Threads
  PRIVATE Boost::headers nlohmann_json::nlohmann_json)

# MQTT output (docs/mqtt.md): per-frame tracks, track events and per-source
# state published to a broker. libmosquitto stays inside mqtt_publisher.cc.
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET GLOBAL libmosquitto)
add_library(cuetrack_mqtt STATIC
  mqtt_publisher.cc
)
target_link_libraries(cuetrack_mqtt
  PUBLIC cuetrack_net cuetrack_frame cuetrack_core Threads::Threads
  PRIVATE PkgConfig::MOSQUITTO nlohmann_json::nlohmann_json)
