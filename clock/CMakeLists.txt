# clock: the lockstep clock (virtual time in ticks) and the plant link that
# rides on its messages. Below bus/, firmware/platform, sim/ and host/.
add_library(vcanoid_clock STATIC clock.cc)
target_link_libraries(vcanoid_clock PRIVATE vcanoid_common)
