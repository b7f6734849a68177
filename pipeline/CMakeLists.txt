add_subdirectory(core)
add_subdirectory(refocus)
add_subdirectory(compute)
add_subdirectory(depth)
