# delta-estimator-error: torque error of the numerical derivative estimator on the
# report's test trajectory against exact derivatives (prints a Markdown table).
add_executable(delta-estimator-error main.cpp)
target_link_libraries(delta-estimator-error PRIVATE delta_model delta_warnings)
