vcanoid_add_test(console_parser_test SOURCES console_parser_test.cc LIBS vcanoid_console LABELS unit)
vcanoid_add_test(safety_supervisor_test SOURCES safety_supervisor_test.cc LIBS vcanoid_host LABELS unit)
vcanoid_add_test(can_master_test SOURCES can_master_test.cc LIBS vcanoid_host LABELS unit)
