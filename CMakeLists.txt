cmake_minimum_required(VERSION 3.22)
project(qtrack VERSION 0.1.0 LANGUAGES C)

# QTRACK_CORE_ONLY: build only the portable core (cross builds for Cortex-M).
option(QTRACK_CORE_ONLY "Build only the portable core library" OFF)
option(QTRACK_WERROR "Treat warnings as errors" ON)
option(QTRACK_LIBFUZZER "Build the libFuzzer targets (clang)" OFF)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

add_compile_options(-Wall -Wextra -Wshadow -Wstrict-prototypes -Wmissing-prototypes)
if(QTRACK_WERROR)
  add_compile_options(-Werror)
endif()

add_subdirectory(firmware/core)
add_subdirectory(hal/usb)
add_subdirectory(hal/imu)

# QTRACK_BOARD: a bare-metal board image (boards/<name>) instead of the host build.
set(QTRACK_BOARD "" CACHE STRING "Bare-metal board to build (e.g. qemu-mps2-an386)")
if(QTRACK_BOARD)
  add_subdirectory(firmware/app)
  add_subdirectory(boards/${QTRACK_BOARD})
  return()
endif()

if(QTRACK_CORE_ONLY)
  add_subdirectory(tests/cross)
  return()
endif()

enable_testing()
find_package(Python3 COMPONENTS Interpreter)
add_subdirectory(hal/sim)
add_subdirectory(firmware/app)
add_subdirectory(boards/sim)
# the Linux-board firmware, wherever libgpiod is installed (tools/deps.sh test installs it)
find_package(PkgConfig)
if(PKG_CONFIG_FOUND)
  pkg_check_modules(GPIOD IMPORTED_TARGET libgpiod>=1.6)
endif()
if(GPIOD_FOUND)
  add_subdirectory(boards/sbc)
endif()
add_subdirectory(host)
add_subdirectory(tests)
