# Without the allocation hooks: the pure parts of the real-time layer.
delta_add_test(rt_unit_test
  SOURCES histogram_test.cpp stats_test.cpp clock_test.cpp queue_log_test.cpp
          setup_test.cpp notify_test.cpp
  LIBS delta_rt)
# With the hooks: the allocation guard, the seccomp guard and the cycle proof.
delta_add_test(rt_guard_test
  SOURCES guard_test.cpp
  LIBS delta_rt delta_rt_alloc_hooks)
