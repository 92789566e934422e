add_subdirectory(none)
add_subdirectory(regular)
add_subdirectory(mixed)
