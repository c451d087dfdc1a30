# The qtrack host tool. qtrack_host holds everything but main(), so that tests and
# benchmarks link the same code.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
pkg_check_modules(HIDAPI REQUIRED IMPORTED_TARGET hidapi-hidraw)
# qtrack view: HTTP and WebSocket (libwebsockets), the page's messages (cJSON)
pkg_check_modules(LWS REQUIRED IMPORTED_TARGET libwebsockets)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
find_package(Threads REQUIRED)

# qtrack_hostlib: the small shared host library (CSV, poses, output files, option parsing), linked by the
# CLI and by the simulated board.
add_library(qtrack_hostlib STATIC lib/csv.c lib/poses.c lib/out.c lib/opt.c)
target_include_directories(qtrack_hostlib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/lib)
target_link_libraries(qtrack_hostlib PUBLIC qtrack_core m)
set_target_properties(qtrack_hostlib PROPERTIES QTRACK_LAYER hostlib)

add_library(qtrack_host STATIC cmd_integrate.c cmd_demo.c cmd_sim.c learn.c cmd_limits.c cmd_descriptor.c cmd_fuse.c magcal.c link.c stream.c cmd_stream.c cmd_info.c cmd_tare.c cmd_upload.c cmd_download.c session.c cmd_sim_device.c cmd_frame.c cmd_flash.c plot.c calib.c cmd_config.c cmd_calibrate.c view.c cmd_view.c relative.c)
target_include_directories(qtrack_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qtrack_host PUBLIC qtrack_hostlib qtrack_core qtrack_sim qtrack_usb PkgConfig::CAIRO PkgConfig::HIDAPI
                      PkgConfig::LWS PkgConfig::CJSON Threads::Threads m)
target_compile_definitions(qtrack_host PRIVATE QTRACK_VERSION="${PROJECT_VERSION}"
                           QTRACK_VIEW_SRC="${CMAKE_CURRENT_SOURCE_DIR}/view")

add_executable(qtrack main.c)
target_link_libraries(qtrack PRIVATE qtrack_host)
target_compile_definitions(qtrack PRIVATE QTRACK_VERSION="${PROJECT_VERSION}")
install(TARGETS qtrack RUNTIME DESTINATION bin)
# non-root access to the device's hidraw nodes (make install)
install(FILES ${PROJECT_SOURCE_DIR}/tools/99-qtrack.rules DESTINATION /etc/udev/rules.d)
# the page of qtrack view, found beside the installed tool (bin/../share/qtrack/view)
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/view/ DESTINATION share/qtrack/view)
