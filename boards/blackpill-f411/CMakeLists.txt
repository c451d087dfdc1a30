# STM32F411 "Black Pill" (Cortex-M4F, 96 MHz): the float path, USB through the OTG_FS port.
# Outputs qtrack-blackpill-f411.elf and .bin (for dfu-util / qtrack flash).
add_executable(qtrack-blackpill-f411.elf board.c startup.c ${PROJECT_SOURCE_DIR}/hal/stm32/otgfs.c
               ${PROJECT_SOURCE_DIR}/hal/store/flashstore.c)
target_include_directories(qtrack-blackpill-f411.elf PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                           ${PROJECT_SOURCE_DIR}/hal/stm32 ${PROJECT_SOURCE_DIR}/hal/store)
target_link_libraries(qtrack-blackpill-f411.elf PRIVATE qtrack_app qtrack_usb qtrack_imu qtrack_w25q m)
set(_ld ${CMAKE_CURRENT_SOURCE_DIR}/link.ld)
target_link_options(qtrack-blackpill-f411.elf PRIVATE -nostartfiles --specs=nano.specs --specs=nosys.specs -T${_ld}
                    -Wl,-Map=qtrack-blackpill-f411.map)
set_target_properties(qtrack-blackpill-f411.elf PROPERTIES LINK_DEPENDS ${_ld})
add_custom_command(TARGET qtrack-blackpill-f411.elf POST_BUILD
                   COMMAND ${CMAKE_OBJCOPY} -O binary --gap-fill 0xFF qtrack-blackpill-f411.elf qtrack-blackpill-f411.bin
                   COMMENT "qtrack-blackpill-f411.bin")
