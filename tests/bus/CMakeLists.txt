# bus component tests
vcanoid_add_test(frame_test SOURCES frame_test.cc LIBS vcanoid_frame LABELS unit)
