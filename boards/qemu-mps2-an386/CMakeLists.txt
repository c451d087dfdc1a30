# The Cortex-M4F QEMU board (mps2-an386): firmware/app as a bare-metal image.
add_executable(qtrack-mps2-an386.elf main.c ${PROJECT_SOURCE_DIR}/hal/cortexm/startup.c
               ${PROJECT_SOURCE_DIR}/hal/cortexm/semihost.c ${PROJECT_SOURCE_DIR}/hal/ramstore/ramstore.c)
target_include_directories(qtrack-mps2-an386.elf PRIVATE ${PROJECT_SOURCE_DIR}/hal/cortexm)
target_link_libraries(qtrack-mps2-an386.elf PRIVATE qtrack_app m)
target_link_options(qtrack-mps2-an386.elf PRIVATE -nostartfiles --specs=nano.specs --specs=nosys.specs
                    -T${CMAKE_CURRENT_SOURCE_DIR}/link.ld -Wl,-Map=qtrack-mps2-an386.map)
set_target_properties(qtrack-mps2-an386.elf PROPERTIES LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/link.ld)
