vcanoid_add_test(format_test SOURCES format_test.cc LABELS unit)
vcanoid_add_test(os_test SOURCES os_test.cc LIBS vcanoid_common LABELS unit)
