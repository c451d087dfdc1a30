# The qtrack host tool. qtrack_host holds everything but main(), so that tests and
# benchmarks link the same code.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
pkg_check_modules(HIDAPI REQUIRED IMPORTED_TARGET hidapi-hidraw)

# qtrack_hostlib: the small shared host library (CSV, poses, output files, option parsing), linked by the
# CLI and by the simulated board.
add_library(qtrack_hostlib STATIC lib/csv.c lib/poses.c lib/out.c lib/opt.c)
target_include_directories(qtrack_hostlib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/lib)
target_link_libraries(qtrack_hostlib PUBLIC qtrack_core m)
set_target_properties(qtrack_hostlib PROPERTIES QTRACK_LAYER hostlib)

add_library(qtrack_host STATIC cmd_integrate.c cmd_demo.c cmd_sim.c learn.c cmd_limits.c cmd_descriptor.c cmd_fuse.c magcal.c link.c stream.c cmd_stream.c cmd_info.c cmd_tare.c cmd_upload.c cmd_download.c session.c cmd_sim_device.c cmd_frame.c cmd_flash.c plot.c calib.c cmd_config.c cmd_calibrate.c)
target_include_directories(qtrack_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qtrack_host PUBLIC qtrack_hostlib qtrack_core qtrack_sim qtrack_usb PkgConfig::CAIRO PkgConfig::HIDAPI m)
target_compile_definitions(qtrack_host PRIVATE QTRACK_VERSION="${PROJECT_VERSION}")

add_executable(qtrack main.c)
target_link_libraries(qtrack PRIVATE qtrack_host)
target_compile_definitions(qtrack PRIVATE QTRACK_VERSION="${PROJECT_VERSION}")
install(TARGETS qtrack RUNTIME DESTINATION bin)
# non-root access to the device's hidraw nodes (make install)
install(FILES ${PROJECT_SOURCE_DIR}/tools/99-qtrack.rules DESTINATION /etc/udev/rules.d)
