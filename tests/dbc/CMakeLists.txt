# Tests of the dbc component (label "unit").
vcanoid_add_test(dbc_test EXTERNAL SOURCES dbc_test.cc LIBS vcanoid_dbc LABELS unit)
vcanoid_add_test(e2e_test SOURCES e2e_test.cc LIBS vcanoid_e2e LABELS unit)
vcanoid_add_test(protocol_test SOURCES protocol_test.cc LIBS vcanoid_protocol vcanoid_dbc LABELS unit)

# The generator must also produce working code for real-world DBCs: generate
# header-only codecs for two shared test files (Motorola signals, value
# tables; multiplexing, an unflagged 29-bit id) and compile them into the
# test (ExternalDbcGen, label external). Left out when the data is absent.
set(_testdbc "${VCANOID_TESTDATA_DIR}/dbc")
set(_testgen_dir "${CMAKE_CURRENT_BINARY_DIR}/generated")
set(_testgen_headers "")
if(EXISTS "${_testdbc}/ESR.dbc" AND EXISTS "${_testdbc}/fca_giorgio.dbc")
  foreach(_name esr:ESR fca_giorgio:fca_giorgio)
    string(REPLACE ":" ";" _pair "${_name}")
    list(GET _pair 0 _ns)
    list(GET _pair 1 _file)
    set(_out "${_testgen_dir}/testgen/${_ns}.h")
    add_custom_command(
      OUTPUT "${_out}"
      COMMAND ${CMAKE_COMMAND} -E make_directory "${_testgen_dir}/testgen"
      COMMAND vcanoid-dbcgen "${_testdbc}/${_file}.dbc" --quiet
              --namespace vcanoid::testgen::${_ns} --out-header "${_out}"
      DEPENDS vcanoid-dbcgen "${_testdbc}/${_file}.dbc"
      COMMENT "Generating test codec ${_ns}.h from ${_file}.dbc"
      VERBATIM)
    list(APPEND _testgen_headers "${_out}")
  endforeach()
endif()
# Extended multiplexing (mNM + SG_MUL_VAL_), from a file in this folder.
set(_extmux_out "${_testgen_dir}/testgen/extmux.h")
add_custom_command(
  OUTPUT "${_extmux_out}"
  COMMAND ${CMAKE_COMMAND} -E make_directory "${_testgen_dir}/testgen"
  COMMAND vcanoid-dbcgen "${CMAKE_CURRENT_SOURCE_DIR}/extended_mux.dbc" --quiet
          --namespace vcanoid::testgen::extmux --out-header "${_extmux_out}"
  DEPENDS vcanoid-dbcgen "${CMAKE_CURRENT_SOURCE_DIR}/extended_mux.dbc"
  COMMENT "Generating test codec extmux.h from extended_mux.dbc"
  VERBATIM)
list(APPEND _testgen_extra "${_extmux_out}")
vcanoid_add_test(dbcgen_test EXTERNAL SOURCES ${_testgen_extra} dbcgen_test.cc ${_testgen_headers}
                 LIBS vcanoid_dbcgen vcanoid_e2e LABELS unit)
target_include_directories(dbcgen_test PRIVATE "${_testgen_dir}")
if(_testgen_headers)
  target_compile_definitions(dbcgen_test PRIVATE VCANOID_HAVE_TESTGEN=1)
endif()
vcanoid_add_test(dbc_writer_test EXTERNAL SOURCES dbc_writer_test.cc LIBS vcanoid_dbc LABELS unit)
vcanoid_add_test(dbc_check_test EXTERNAL SOURCES dbc_check_test.cc LIBS vcanoid_dbc LABELS unit)
# The hand-written deviation corpus (tests/dbc/corpus/): golden findings,
# strict refusals, round trip.
vcanoid_add_test(dbc_corpus_test SOURCES dbc_corpus_test.cc LIBS vcanoid_dbc LABELS unit)
add_test(NAME dbc_check_cli_test COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/dbc_check_cli_test.sh
         $<TARGET_FILE:vcanoid> ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
set_tests_properties(dbc_check_cli_test PROPERTIES LABELS integration TIMEOUT 120)
vcanoid_add_test(bus_load_test SOURCES bus_load_test.cc LIBS vcanoid_dbc_load LABELS unit)

# Decoding agrees with canmatrix (Debian's python3-canmatrix, run by
# /usr/bin/python3; tools/install-deps --test installs it): random payloads
# for every message, every physical value compared, the disagreements that
# are canmatrix's documented in the script. The corpus and vcanoid.dbc here;
# the shared real-world files in _external (label external).
set(_crosscheck /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/canmatrix_crosscheck.py --vcanoid $<TARGET_FILE:vcanoid>)
add_test(NAME dbc_canmatrix_test COMMAND ${_crosscheck} --min-values 5000
         ${CMAKE_CURRENT_SOURCE_DIR}/corpus ${VCANOID_SOURCE_DIR}/dbc/vcanoid.dbc)
set_tests_properties(dbc_canmatrix_test PROPERTIES LABELS integration TIMEOUT 120)
add_test(NAME dbc_canmatrix_test_external COMMAND ${_crosscheck} --min-values 50000 ${_testdbc})
set_tests_properties(dbc_canmatrix_test_external PROPERTIES LABELS external TIMEOUT 300)
if(NOT VCANOID_HAVE_TESTDATA)
  set_tests_properties(dbc_canmatrix_test_external PROPERTIES DISABLED TRUE)
endif()

# Fuzz targets (tests/CMakeLists.txt: NAME_replay with gcc, NAME_fuzz with clang).
vcanoid_add_fuzzer(dbc_parser_fuzz SOURCES dbc_parser_fuzz.cc LIBS vcanoid_dbc)
vcanoid_add_fuzzer(dbc_decoder_fuzz SOURCES dbc_decoder_fuzz.cc LIBS vcanoid_dbc)
target_compile_definitions(dbc_decoder_fuzz PRIVATE VCANOID_SOURCE_DIR="${VCANOID_SOURCE_DIR}")
