add_subdirectory(unit)
add_subdirectory(host)
add_subdirectory(bench)
add_subdirectory(fuzz)
