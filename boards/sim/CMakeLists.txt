# The simulated board: firmware/app on the simulator, linked over stdin/stdout; the -fixed
# variant runs the integer path (the host twin of the Cortex-M0 image).
foreach(v IN ITEMS "" "-fixed")
  if(v STREQUAL "")
    set(lib qtrack_app)
  else()
    set(lib qtrack_app_fixed)
  endif()
  add_executable(qtrack-sim-board${v} main.c ${PROJECT_SOURCE_DIR}/hal/store/ramstore.c
                 ${PROJECT_SOURCE_DIR}/hal/store/ramlog.c)
  target_compile_definitions(qtrack-sim-board${v} PRIVATE HAL_LOG_RAM=2097152) # the sample log: 2 MiB of RAM flash (a session of 100,000 samples fits)
  target_include_directories(qtrack-sim-board${v} PRIVATE ${PROJECT_SOURCE_DIR}/hal/store)
  target_link_libraries(qtrack-sim-board${v} PRIVATE ${lib} qtrack_sim qtrack_hostlib m) # qtrack_hostlib: the CSV pose reader
  install(TARGETS qtrack-sim-board${v} RUNTIME DESTINATION bin)
endforeach()
