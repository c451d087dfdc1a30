# The recordings the real-data tests read (tests/data, compressed), unpacked into the build tree.
set(QTRACK_TEST_DATA ${CMAKE_CURRENT_BINARY_DIR}/data)
add_test(NAME data_unpack COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/data/unpack.py ${QTRACK_TEST_DATA})
set_tests_properties(data_unpack PROPERTIES FIXTURES_SETUP test_data)
add_subdirectory(unit)
add_subdirectory(host)
add_subdirectory(bench)
add_subdirectory(fuzz)
add_subdirectory(kernel)

# the layering (docs/architecture.md): includes checked from the sources, links at configure
# time (cmake/layers.cmake), each checker seen to catch a violation
add_test(NAME arch_layers_includes COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/arch/check_layers.py ${PROJECT_SOURCE_DIR})
add_test(NAME arch_layers_selftest COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/arch/check_layers.py --self-test)
add_test(NAME arch_layers_links COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/arch/test_link_layers.py ${PROJECT_SOURCE_DIR})
