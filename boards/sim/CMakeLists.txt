# The simulated board: firmware/app on the simulator, linked over stdin/stdout.
add_executable(qtrack-sim-board main.c ${PROJECT_SOURCE_DIR}/hal/ramstore/ramstore.c)
target_link_libraries(qtrack-sim-board PRIVATE qtrack_app qtrack_sim m)
install(TARGETS qtrack-sim-board RUNTIME DESTINATION bin)
