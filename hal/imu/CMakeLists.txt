# IMU chip drivers over a register bus (imu.h); portable, built for the Cortex-M presets too.
add_library(qtrack_imu STATIC imu.c)
target_include_directories(qtrack_imu PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qtrack_imu PUBLIC qtrack_core)
