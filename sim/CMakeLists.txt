add_subdirectory(clock)
