# delta-ident: the filter, the constrained least squares, the excitation, the telemetry
# checks, the fit on synthetic telemetry of a known robot, the program's refusals.
if(TARGET delta-ident)
  delta_add_test(ident_tests SOURCES test_ident.cpp LIBS delta_ident delta_config)
  target_compile_definitions(ident_tests PRIVATE DELTA_IDENT="$<TARGET_FILE:delta-ident>"
                             DELTA_CONFIG_YAML="${PROJECT_SOURCE_DIR}/config/delta.yaml"
                             DELTA_CLOSEDLOOP_YAML="${PROJECT_SOURCE_DIR}/config/closedloop/closedloop.yaml")
  add_dependencies(ident_tests delta-ident)
endif()
