# hal/linux: what a Linux board needs behind hal.h -- the i2c-dev register bus for the IMU
# drivers, the HID gadget's /dev/hidgN, the model file; system calls through lx_sys for tests.
# The libgpiod lines (gpio_gpiod1.c) are linked by the board program itself.
add_library(qtrack_linux STATIC lx_sys.c i2cdev.c hidg.c store.c)
target_include_directories(qtrack_linux PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qtrack_linux PUBLIC qtrack_imu qtrack_core)
