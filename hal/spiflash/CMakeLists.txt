# SPI NOR flash (w25q.h): the sample log's external store; portable, built for the Cortex-M presets too.
add_library(qtrack_w25q STATIC w25q.c)
target_include_directories(qtrack_w25q PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qtrack_w25q PUBLIC qtrack_core)
