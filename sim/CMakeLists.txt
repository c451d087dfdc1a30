# The simulator: closed-form motions and (later) the sensor model, shared by the host
# tool, the sim board and the tests.
add_library(qtrack_sim STATIC sim_motion.c sim_scenario.c sim_sensor.c sim_exper.c)
target_include_directories(qtrack_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qtrack_sim PUBLIC qtrack_core m)
