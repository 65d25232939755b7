# Fuzzing: one libFuzzer binary per parser, each with a committed seed corpus in
# corpus/<name>/ (written by tools/fuzz/make_corpus.py).
#
# Two builds are involved:
#  - the normal (g++) build registers ONE test, `fuzz` (label fuzz), that runs
#    tools/fuzz/run.sh: it configures build-fuzz with clang and -DDELTA_FUZZ=ON, builds
#    the fuzzers, runs each for a bounded time and prints the table of RELIABILITY.md;
#  - the clang build (DELTA_FUZZ=ON, see cmake/Sanitizers.cmake) defines the fuzzers
#    (target delta_fuzzers builds them all) and a test fuzz.<name> per fuzzer.
# A finding (crash, failed property, hang over -timeout, leak, UB) fails the run.
#
# To add a fuzzer: write fuzz_<name>.cpp (LLVMFuzzerTestOneInput; fuzz_input.hpp has the
# byte reader and the frame record format), add one delta_add_fuzzer() line below and
# its seeds to tools/fuzz/make_corpus.py.

set(DELTA_FUZZ_SECONDS 20 CACHE STRING "Seconds each fuzzer runs in the fuzz tests")
option(DELTA_FUZZ_TEST "Register the fuzz test (tools/fuzz/run.sh) in the normal build" ON)

set(DELTA_FUZZ_RUN ${PROJECT_SOURCE_DIR}/tools/fuzz/run.sh)

if(DELTA_FUZZ)
  add_custom_target(delta_fuzzers)

  # delta_add_fuzzer(NAME SOURCES ... LIBS ...): binary fuzz_<NAME>, test fuzz.<NAME>.
  function(delta_add_fuzzer name)
    cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
    add_executable(fuzz_${name} ${F_SOURCES})
    target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    # -Werror here even when DELTA_WERROR is off for the clang build of the libraries.
    target_compile_options(fuzz_${name} PRIVATE -Werror)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(fuzz_${name} PRIVATE ${F_LIBS} delta_warnings)
    add_dependencies(delta_fuzzers fuzz_${name})
    add_test(NAME fuzz.${name}
             COMMAND bash ${DELTA_FUZZ_RUN} --run-only ${CMAKE_BINARY_DIR} ${name})
    set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz
                         TIMEOUT 300 ENVIRONMENT "DELTA_FUZZ_SECONDS=${DELTA_FUZZ_SECONDS}")
  endfunction()

  delta_add_fuzzer(config_yaml SOURCES fuzz_config_yaml.cpp LIBS delta_config)
  delta_add_fuzzer(trajectory_csv SOURCES fuzz_trajectory_csv.cpp LIBS delta_config)
  delta_add_fuzzer(canopen_codecs SOURCES fuzz_canopen_codecs.cpp LIBS delta_canopen delta_io)
  delta_add_fuzzer(pdo SOURCES fuzz_pdo.cpp LIBS delta_canopen)
  delta_add_fuzzer(sdo_client SOURCES fuzz_sdo_client.cpp LIBS delta_canopen)
  delta_add_fuzzer(eds SOURCES fuzz_eds.cpp LIBS delta_canopen)
  if(TARGET delta_sim_drives)
    delta_add_fuzzer(sim_drive SOURCES fuzz_sim_drive.cpp LIBS delta_sim_drives)
    delta_add_fuzzer(master SOURCES fuzz_master.cpp LIBS delta_canopen delta_sim_drives)
  endif()
  if(TARGET delta_control)
    delta_add_fuzzer(pose_frames SOURCES fuzz_pose_frames.cpp LIBS delta_control)
  endif()
  if(TARGET delta_node)
    delta_add_fuzzer(status_request SOURCES fuzz_status_request.cpp LIBS delta_node)
    target_compile_definitions(fuzz_status_request PRIVATE DELTA_CONFIG_YAML="${PROJECT_SOURCE_DIR}/config/delta.yaml")
  endif()
elseif(DELTA_FUZZ_TEST AND NOT DELTA_SANITIZE)
  # Builds and runs every fuzzer in build-fuzz (clang), about 5 minutes on 2 cores.
  add_test(NAME fuzz COMMAND bash ${DELTA_FUZZ_RUN})
  set_tests_properties(fuzz PROPERTIES LABELS fuzz TIMEOUT 1500
                       ENVIRONMENT "DELTA_FUZZ_SECONDS=${DELTA_FUZZ_SECONDS}")
endif()
