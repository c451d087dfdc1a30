# qtrack-sbc: the firmware as a Linux program on a board in USB device mode (docs/boards/sbc.md).
# Built natively (preset sbc, or within the host build when libgpiod is there).
find_package(PkgConfig REQUIRED)
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod>=1.6)
if(NOT TARGET qtrack_linux)
  add_subdirectory(${PROJECT_SOURCE_DIR}/hal/linux ${CMAKE_BINARY_DIR}/hal/linux)
endif()
# the board's settings file (/etc/qtrack.conf), a library of its own for its unit test
add_library(qtrack_sbc_conf STATIC conf.c)
target_include_directories(qtrack_sbc_conf PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qtrack_sbc_conf PUBLIC qtrack_imu qtrack_core)
add_executable(qtrack-sbc main.c ${PROJECT_SOURCE_DIR}/hal/linux/gpio_gpiod1.c)
target_link_libraries(qtrack-sbc PRIVATE qtrack_sbc_conf qtrack_linux qtrack_app PkgConfig::GPIOD m)

include(GNUInstallDirs)
install(TARGETS qtrack-sbc RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(PROGRAMS ${PROJECT_SOURCE_DIR}/tools/sbc-gadget.sh DESTINATION ${CMAKE_INSTALL_LIBEXECDIR}/qtrack)
install(FILES ${PROJECT_SOURCE_DIR}/tools/qtrack-sbc.service DESTINATION lib/systemd/system)
# the example configuration, unless one is there already
install(CODE "if(NOT EXISTS \$ENV{DESTDIR}/etc/qtrack.conf)
  file(INSTALL ${PROJECT_SOURCE_DIR}/tools/qtrack.conf DESTINATION /etc)
endif()")
