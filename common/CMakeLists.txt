# common: OS helpers (time sources, Unix socket addresses), the one lookup
# for shipped data, and loadable modules. The lowest layer: it includes
# nothing else of vcanoid.
add_library(vcanoid_common STATIC os.cc resource.cc module.cc)
target_link_libraries(vcanoid_common PRIVATE ${CMAKE_DL_LIBS})
