# The device program; boards link it with their hal.h implementation. qtrack_app runs the
# float filter, qtrack_app_fixed the integer one (APP_FIXED, for cores without an FPU).
add_library(qtrack_app STATIC app.c)
target_include_directories(qtrack_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qtrack_app PUBLIC qtrack_core)
add_library(qtrack_app_fixed STATIC app.c)
target_include_directories(qtrack_app_fixed PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(qtrack_app_fixed PUBLIC APP_FIXED=1)
target_link_libraries(qtrack_app_fixed PUBLIC qtrack_core)
# board-chosen sizes, e.g. "HAL_MODEL_MAX=2048" (they change app_t's layout, so
# they travel with the library to everything that links it)
set(QTRACK_APP_DEFS "" CACHE STRING "Compile definitions of the device program (buffer sizes)")
if(QTRACK_APP_DEFS)
  target_compile_definitions(qtrack_app PUBLIC ${QTRACK_APP_DEFS})
  target_compile_definitions(qtrack_app_fixed PUBLIC ${QTRACK_APP_DEFS})
endif()
