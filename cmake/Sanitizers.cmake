# Sanitizer and fuzzing instrumentation for the whole build. Included from the top-level
# CMakeLists.txt before the layers, so the flags reach every target defined afterwards
# (the libraries, the tests and the fuzz targets alike).
#
#   -DDELTA_SANITIZE=address,undefined   AddressSanitizer + UndefinedBehaviorSanitizer
#                                        (g++ or clang), as tools/sanitize.sh builds build-asan
#   -DDELTA_SANITIZE=thread              ThreadSanitizer (build-tsan)
#   -DDELTA_FUZZ=ON                      clang only: libFuzzer coverage instrumentation with
#                                        ASan + UBSan on every target; tests/fuzz then builds
#                                        one libFuzzer binary per parser (tools/fuzz/run.sh
#                                        configures build-fuzz that way)
#
# Every sanitizer stops at its first report (-fno-sanitize-recover=all), so a finding
# fails the test that triggers it instead of scrolling past.

set(DELTA_SANITIZE "" CACHE STRING
    "Comma-separated -fsanitize= list for every target (e.g. address,undefined or thread)")
option(DELTA_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only)" OFF)

if(DELTA_FUZZ AND DELTA_SANITIZE)
  message(FATAL_ERROR "DELTA_FUZZ already implies address,undefined; leave DELTA_SANITIZE empty")
endif()

if(DELTA_SANITIZE)
  string(REPLACE ";" "," _delta_san "${DELTA_SANITIZE}")
  if(_delta_san MATCHES "thread" AND _delta_san MATCHES "address")
    message(FATAL_ERROR "ThreadSanitizer cannot be combined with AddressSanitizer")
  endif()
  message(STATUS "delta-ct: sanitizers ${_delta_san}")
  add_compile_options(-fsanitize=${_delta_san} -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${_delta_san} -fno-sanitize-recover=all)
endif()

if(DELTA_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DELTA_FUZZ needs clang (libFuzzer): configure with CC=clang CXX=clang++")
  endif()
  message(STATUS "delta-ct: libFuzzer build (fuzzer-no-link, address, undefined)")
  # Coverage feedback for libFuzzer in the libraries too; the fuzz targets add
  # -fsanitize=fuzzer at link time (libFuzzer's main).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
endif()
