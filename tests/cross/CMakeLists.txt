# Cross-build checks of the core (presets core-m0 / core-m4f).
# fixonly: an image that uses only the fixed-point path, linked without libc or libm
# (-nostdlib, libgcc only). The link fails if the fixed path calls libm, and the symbol
# check fails if it pulls in any software floating point.
add_executable(fixonly fixonly.c)
target_link_libraries(fixonly PRIVATE qtrack_core)
target_link_options(fixonly PRIVATE -nostdlib -Wl,--gc-sections -Wl,-e,fixonly_entry)
target_link_libraries(fixonly PRIVATE gcc)
add_custom_command(TARGET fixonly POST_BUILD
  COMMAND ${CMAKE_COMMAND} -DNM=arm-none-eabi-nm -DELF=$<TARGET_FILE:fixonly>
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_nofloat.cmake
  COMMENT "fixonly: checking the fixed-point path for float and libm symbols")
