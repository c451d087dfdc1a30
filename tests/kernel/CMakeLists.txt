# The real-kernel layer: Debian's own kernels (bookworm 6.1, bookworm-backports 6.12) booted in
# qemu-system-x86_64 with a small initramfs, the SBC program, the host tool and the real USB,
# HID, IIO, I2C and GPIO stacks inside (tests/kernel/guest.py; docs/boards/sbc.md). Only in the
# plain host build: the guest carries the binaries with the libraries ldd names, no sanitizer
# runtimes.
if(NOT TARGET qtrack-sbc OR CMAKE_C_FLAGS MATCHES "sanitize")
  return()
endif()
add_executable(cp2112_emu cp2112_emu.c ${PROJECT_SOURCE_DIR}/tests/unit/hal/imu_fake.c)
target_include_directories(cp2112_emu PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit/hal)
target_link_libraries(cp2112_emu PRIVATE qtrack_imu m)
