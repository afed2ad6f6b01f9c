vcanoid_add_test(clock_test SOURCES clock_test.cc LIBS vcanoid_clock Threads::Threads LABELS unit)
