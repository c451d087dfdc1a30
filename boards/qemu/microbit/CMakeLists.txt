# The Cortex-M0 QEMU board (micro:bit, 16 KiB RAM): the fixed-point path, small buffers.
include(${CMAKE_CURRENT_LIST_DIR}/../image.cmake)
qtrack_board_image(qtrack-microbit qtrack_app_fixed ${CMAKE_CURRENT_SOURCE_DIR}/link.ld board.c)
target_compile_definitions(qtrack-microbit.elf PRIVATE HAL_LOG_BOARD=1) # its sample log: its own flash (board.c)
# the cost bench: fixed point, and the float path on the same core (soft-float) for comparison
qtrack_bench_image(qtrack-bench-microbit qtrack_app_fixed ${CMAKE_CURRENT_SOURCE_DIR}/link.ld)
qtrack_bench_image(qtrack-bench-microbit-soft qtrack_app ${CMAKE_CURRENT_SOURCE_DIR}/link.ld)
