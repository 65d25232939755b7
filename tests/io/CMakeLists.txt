# Transport unit tests that need no kernel CAN support.
file(GLOB DELTA_IO_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
delta_add_test(io_tests SOURCES ${DELTA_IO_TESTS} LIBS delta_io Threads::Threads)
