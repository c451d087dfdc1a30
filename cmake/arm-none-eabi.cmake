# Toolchain for bare-metal Arm (Debian gcc-arm-none-eabi + libnewlib-arm-none-eabi).
# QTRACK_CPU_FLAGS selects the core, e.g. "-mcpu=cortex-m0 -mthumb".
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)
set(QTRACK_CPU_FLAGS "" CACHE STRING "CPU flags for the Cortex-M target")
set(CMAKE_C_FLAGS_INIT "${QTRACK_CPU_FLAGS} -ffunction-sections -fdata-sections")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${QTRACK_CPU_FLAGS} -Wl,--gc-sections")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
