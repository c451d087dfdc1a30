# The QEMU board family: what its machines share (replaying device, startup, semihosting).
set(QTRACK_QEMU_DIR ${CMAKE_CURRENT_LIST_DIR})
# qtrack_board_image(NAME APP_LIB LINKER_SCRIPT SOURCES...): a bare-metal QEMU board image,
# the replaying device (replay.c) with the board's UART (board.h).
function(qtrack_board_image name app ld)
  add_executable(${name}.elf ${ARGN} ${QTRACK_QEMU_DIR}/replay.c
                 ${QTRACK_QEMU_DIR}/startup.c ${QTRACK_QEMU_DIR}/semihost.c
                 ${PROJECT_SOURCE_DIR}/hal/store/ramstore.c ${PROJECT_SOURCE_DIR}/hal/store/ramlog.c)
  target_include_directories(${name}.elf PRIVATE ${QTRACK_QEMU_DIR})
  target_link_libraries(${name}.elf PRIVATE ${app} m)
  target_link_options(${name}.elf PRIVATE -nostartfiles --specs=nano.specs --specs=nosys.specs -T${ld}
                      -Wl,-Map=${name}.map)
  set_target_properties(${name}.elf PROPERTIES LINK_DEPENDS ${ld})
endfunction()

# qtrack_bench_image(NAME APP_LIB LINKER_SCRIPT): the on-target cost bench (bench.c) for make bench;
# its store is the model file (no ramstore)
function(qtrack_bench_image name app ld)
  add_executable(${name}.elf ${QTRACK_QEMU_DIR}/bench.c ${QTRACK_QEMU_DIR}/startup.c
                 ${QTRACK_QEMU_DIR}/semihost.c)
  target_include_directories(${name}.elf PRIVATE ${QTRACK_QEMU_DIR})
  target_link_libraries(${name}.elf PRIVATE ${app} m)
  target_link_options(${name}.elf PRIVATE -nostartfiles --specs=nano.specs --specs=nosys.specs -T${ld})
  set_target_properties(${name}.elf PROPERTIES LINK_DEPENDS ${ld})
endfunction()
