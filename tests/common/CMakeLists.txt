vcanoid_add_test(format_test SOURCES format_test.cc LABELS unit)
