# The device program; boards link it with their hal.h implementation.
add_library(qtrack_app STATIC app.c)
target_include_directories(qtrack_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qtrack_app PUBLIC qtrack_core)
