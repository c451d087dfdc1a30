# The Cortex-M4F QEMU board (mps2-an386): the float path.
include(${CMAKE_CURRENT_LIST_DIR}/../image.cmake)
qtrack_board_image(qtrack-mps2-an386 qtrack_app ${CMAKE_CURRENT_SOURCE_DIR}/link.ld board.c)
# its sample log: 256 KiB of the SSRAM with NOR flash's rules (hal/store/ramlog.c), for a run
target_compile_definitions(qtrack-mps2-an386.elf PRIVATE HAL_LOG_RAM=262144)
qtrack_bench_image(qtrack-bench-mps2-an386 qtrack_app ${CMAKE_CURRENT_SOURCE_DIR}/link.ld)
