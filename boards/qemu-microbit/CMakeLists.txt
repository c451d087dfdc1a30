# The Cortex-M0 QEMU board (micro:bit, 16 KiB RAM): the fixed-point path, small buffers.
include(${PROJECT_SOURCE_DIR}/hal/cortexm/CMakeLists.txt)
qtrack_board_image(qtrack-microbit qtrack_app_fixed ${CMAKE_CURRENT_SOURCE_DIR}/link.ld board.c)
