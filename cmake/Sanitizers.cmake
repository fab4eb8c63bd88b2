# CUETRACK_SANITIZE: build every target with sanitizers (docs/sanitizers.md).
#   -DCUETRACK_SANITIZE=address,undefined   AddressSanitizer + UBSan (build-asan)
#   -DCUETRACK_SANITIZE=thread              ThreadSanitizer (build-tsan)
# Applied to every compile and link of this project (libraries, the binaries
# the integration tests spawn, the tests). UB is fatal (-fno-sanitize-recover)
# so it fails the test that hit it. -O1 keeps the runs quick while frames
# stay readable in reports.
set(CUETRACK_SANITIZE "" CACHE STRING "Sanitizers for every target: address,undefined | thread | empty")
if(CUETRACK_SANITIZE)
  string(REPLACE "," ";" _san "${CUETRACK_SANITIZE}")
  foreach(s ${_san})
    if(NOT s MATCHES "^(address|undefined|thread|leak)$")
      message(FATAL_ERROR "CUETRACK_SANITIZE: unknown sanitizer '${s}' (address, undefined, thread, leak)")
    endif()
  endforeach()
  if("thread" IN_LIST _san AND ("address" IN_LIST _san OR "leak" IN_LIST _san))
    message(FATAL_ERROR "CUETRACK_SANITIZE: thread cannot be combined with address/leak")
  endif()
  set(_flags -fsanitize=${CUETRACK_SANITIZE} -fno-omit-frame-pointer -O1 -g)
  if("undefined" IN_LIST _san)
    list(APPEND _flags -fno-sanitize-recover=undefined)
  endif()
  if("thread" IN_LIST _san)
    set(CUETRACK_TSAN ON)  # pipeline/CMakeLists.txt: OpenCV's thread count under TSan
  endif()
  add_compile_options(${_flags})
  add_link_options(-fsanitize=${CUETRACK_SANITIZE})
  message(STATUS "cuetrack: sanitizers ${CUETRACK_SANITIZE}")
endif()
