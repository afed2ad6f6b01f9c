# The folders' dependency order (docs/architecture.md): a lower layer never
# includes a higher one. The self-test checks that a break is caught.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME layering_test COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py ${VCANOID_SOURCE_DIR})
add_test(NAME layering_self_test COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py --self-test)
set_tests_properties(layering_test layering_self_test PROPERTIES LABELS unit)
