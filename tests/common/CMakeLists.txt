vcanoid_add_test(os_test SOURCES os_test.cc LIBS vcanoid_common LABELS unit)
