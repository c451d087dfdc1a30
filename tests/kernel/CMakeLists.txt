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
add_executable(hidraw_get hidraw_get.c)

# One guest each, run alone (RUN_SERIAL): they measure rates on an emulated CPU. The kernels
# are fetched into build/kernel once (apt-get download, SHA256 checked; tests/kernel/guest.py)
# by a fixture per series with its own long timeout, so that a slow archive costs waiting
# time, never a guest test's timeout (a 106 MB download at 73 kB/s once took a whole test's
# 600 s). make test starts the same fetch in the background before it builds.
set(KARGS --build ${PROJECT_BINARY_DIR}/.. --qtrack $<TARGET_FILE:qtrack> --sbc $<TARGET_FILE:qtrack-sbc>
          --emu $<TARGET_FILE:cp2112_emu> --hidraw-get $<TARGET_FILE:hidraw_get> --gadget ${PROJECT_SOURCE_DIR}/tools/sbc-gadget.sh)
foreach(series 6.12 6.1)
  add_test(NAME kernel_fetch_${series}
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/guest.py fetch ${PROJECT_BINARY_DIR}/.. ${series})
  set_tests_properties(kernel_fetch_${series} PROPERTIES FIXTURES_SETUP kernel_${series} TIMEOUT 3600)
  foreach(which usb iio i2c-gpio)
    string(REPLACE "-" "_" name ${which})
    set(extra "")
    if(which STREQUAL "usb" AND series STREQUAL "6.1")
      set(extra --minutes 1 --scale 4) # 6.1 shows the documented GET_REPORT limit; the ten minutes run on 6.12
    endif()
    add_test(NAME kernel_${name}_${series}
             COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_kernel.py ${which} ${series} ${KARGS} ${extra})
    set_tests_properties(kernel_${name}_${series} PROPERTIES RUN_SERIAL TRUE TIMEOUT 600 FIXTURES_REQUIRED kernel_${series})
  endforeach()
endforeach()
