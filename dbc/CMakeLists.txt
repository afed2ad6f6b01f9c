# dbc component: DBC parser + runtime codec, E2E protection, code generator,
# and the generated vcanoid protocol library. See docs/dbc.md.

# Runtime DBC parser and signal codec (host and tools; may throw).
add_library(vcanoid_dbc STATIC dbc.cc)
target_include_directories(vcanoid_dbc PUBLIC ${PROJECT_SOURCE_DIR})

# E2E CRC and receiver (firmware core: no exceptions, no heap, no OS headers).
add_library(vcanoid_e2e STATIC e2e.cc)
target_include_directories(vcanoid_e2e PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(vcanoid_e2e PRIVATE -fno-exceptions)
