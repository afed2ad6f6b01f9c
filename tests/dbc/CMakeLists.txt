# Tests of the dbc component (label "unit").
vcanoid_add_test(dbc_test SOURCES dbc_test.cc LIBS vcanoid_dbc LABELS unit)
vcanoid_add_test(e2e_test SOURCES e2e_test.cc LIBS vcanoid_e2e LABELS unit)
vcanoid_add_test(protocol_test SOURCES protocol_test.cc LIBS vcanoid_protocol vcanoid_dbc LABELS unit)
