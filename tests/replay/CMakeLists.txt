# delta-replay: the stream natively; the program on a kernel bus against a candump capture.
if(TARGET delta_replay_stream)
  delta_add_test(test_replay_stream SOURCES test_replay_stream.cpp LIBS delta_replay_stream)
endif()
