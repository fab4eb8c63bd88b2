# Tests mirror the source tree: tests/<area>/ holds the tests of <area>/.
include(CuetrackTest)
add_subdirectory(core)
add_subdirectory(pipeline)
add_subdirectory(eval)
add_subdirectory(net)
add_subdirectory(config)
add_subdirectory(integration)
add_subdirectory(systemd)
