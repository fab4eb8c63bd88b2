# What `cmake --install` puts on a machine besides the binaries: the unit,
# its user, and the default configuration (never overwritten if edited:
# an existing /etc/cuetrack/cuetrackd.yaml is kept; file(INSTALL) adds DESTDIR itself).
install(FILES cuetrackd.service DESTINATION lib/systemd/system)
install(FILES cuetrack.sysusers DESTINATION lib/sysusers.d RENAME cuetrack.conf)
install(CODE "
  if(NOT EXISTS \"\$ENV{DESTDIR}/etc/cuetrack/cuetrackd.yaml\")
    file(INSTALL \"${CMAKE_SOURCE_DIR}/config/cuetrackd.yaml\" DESTINATION /etc/cuetrack)
  endif()")
install(FILES ${CMAKE_SOURCE_DIR}/README.md DESTINATION share/doc/cuetrack)
install(DIRECTORY ${CMAKE_SOURCE_DIR}/docs/ DESTINATION share/doc/cuetrack/docs FILES_MATCHING PATTERN "*.md" PATTERN "*.png")
if(EXISTS ${CMAKE_SOURCE_DIR}/models)
  install(DIRECTORY ${CMAKE_SOURCE_DIR}/models/ DESTINATION share/cuetrack/models
          PATTERN "golden" EXCLUDE PATTERN ".gitignore" EXCLUDE)
endif()
