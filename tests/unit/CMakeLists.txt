# Unit tests mirror the sources: core/test_<module>.c for firmware/core/<module>.c, app/ for
# firmware/app, hal/ for hal/ (with the register-level fakes), sim/ for the simulator,
# boards/ for board code that is not a main().
# Reference vectors come from scipy at test time (tests/ref/quat_ref.py); the fixture
# regenerates them so that no generated file is committed.
add_compile_definitions(_POSIX_C_SOURCE=200809L)
include_directories(${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/app ${CMAKE_CURRENT_SOURCE_DIR}/hal)
set(QUAT_REF ${CMAKE_CURRENT_BINARY_DIR}/quat_ref.txt)
add_test(NAME ref_quat_scipy
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/ref/quat_ref.py -o ${QUAT_REF})
set_tests_properties(ref_quat_scipy PROPERTIES FIXTURES_SETUP quat_ref)

add_executable(test_quat core/test_quat.c)
target_link_libraries(test_quat PRIVATE qtrack_core)
add_test(NAME unit_quat COMMAND test_quat ${QUAT_REF})
set_tests_properties(unit_quat PROPERTIES FIXTURES_REQUIRED quat_ref)

add_executable(test_qfix core/test_qfix.c)
target_link_libraries(test_qfix PRIVATE qtrack_core)
add_test(NAME unit_qfix COMMAND test_qfix ${QUAT_REF})
set_tests_properties(unit_qfix PROPERTIES FIXTURES_REQUIRED quat_ref)

add_executable(test_tait core/test_tait.c)
target_link_libraries(test_tait PRIVATE qtrack_sim)
add_test(NAME unit_tait COMMAND test_tait)

add_executable(test_sim_scenario sim/test_sim_scenario.c)
target_link_libraries(test_sim_scenario PRIVATE qtrack_sim)
add_test(NAME unit_sim_scenario COMMAND test_sim_scenario)

add_executable(test_sim_sensor sim/test_sim_sensor.c)
target_link_libraries(test_sim_sensor PRIVATE qtrack_sim)
add_test(NAME unit_sim_sensor COMMAND test_sim_sensor)

add_executable(test_crc core/test_crc.c)
target_link_libraries(test_crc PRIVATE qtrack_core)
add_test(NAME unit_crc COMMAND test_crc)

add_executable(test_qvol core/test_qvol.c)
target_link_libraries(test_qvol PRIVATE qtrack_sim)
add_test(NAME unit_qvol COMMAND test_qvol)

add_executable(test_proto core/test_proto.c)
target_link_libraries(test_proto PRIVATE qtrack_core)
add_test(NAME unit_proto COMMAND test_proto)

add_executable(test_curve core/test_curve.c)
target_link_libraries(test_curve PRIVATE qtrack_core)
add_test(NAME unit_curve COMMAND test_curve)

add_executable(test_frame core/test_frame.c)
target_link_libraries(test_frame PRIVATE qtrack_core)
add_test(NAME unit_frame COMMAND test_frame)

add_executable(test_usbd hal/test_usbd.c)
target_link_libraries(test_usbd PRIVATE qtrack_usb)
add_test(NAME unit_usbd COMMAND test_usbd)

add_executable(test_fusion core/test_fusion.c)
target_link_libraries(test_fusion PRIVATE qtrack_sim)
add_test(NAME unit_fusion COMMAND test_fusion 600)

# hal/imu drivers against a register-level fake of each chip fed by the simulator
add_executable(test_imu hal/test_imu.c hal/imu_fake.c)
target_link_libraries(test_imu PRIVATE qtrack_imu qtrack_sim)
add_test(NAME unit_imu COMMAND test_imu)

# the STM32F4 OTG_FS port against a fake register block (hal/stm32/otgfs.c)
add_executable(test_otgfs hal/test_otgfs.c hal/otgfs_fake.c ${PROJECT_SOURCE_DIR}/hal/stm32/otgfs.c)
target_compile_definitions(test_otgfs PRIVATE OTGFS_FAKE)
target_include_directories(test_otgfs PRIVATE ${PROJECT_SOURCE_DIR}/hal/stm32)
target_link_libraries(test_otgfs PRIVATE qtrack_usb qtrack_core)
add_test(NAME unit_otgfs COMMAND test_otgfs)

# the two-slot flash model store against a flash that loses power at any operation
add_executable(test_flashstore hal/test_flashstore.c ${PROJECT_SOURCE_DIR}/hal/store/flashstore.c)
target_include_directories(test_flashstore PRIVATE ${PROJECT_SOURCE_DIR}/hal/store)
target_link_libraries(test_flashstore PRIVATE qtrack_core)
add_test(NAME unit_flashstore COMMAND test_flashstore)

# the Linux board (boards/sbc, hal/linux), where libgpiod is installed
if(TARGET qtrack_linux)
  add_executable(test_i2cdev hal/test_imu.c hal/imu_fake.c hal/i2cdev_fake.c)
  target_compile_definitions(test_i2cdev PRIVATE IMU_VIA_I2CDEV)
  target_link_libraries(test_i2cdev PRIVATE qtrack_linux qtrack_imu qtrack_sim m)
  add_test(NAME unit_i2cdev COMMAND test_i2cdev)
  add_executable(test_hidg hal/test_hidg.c app/hal_fake.c)
  target_link_libraries(test_hidg PRIVATE qtrack_linux qtrack_app)
  add_test(NAME unit_hidg COMMAND test_hidg)
  add_executable(test_sbc_conf boards/test_sbc_conf.c)
  target_link_libraries(test_sbc_conf PRIVATE qtrack_sbc_conf)
  add_test(NAME unit_sbc_conf COMMAND test_sbc_conf ${PROJECT_SOURCE_DIR}/tools/qtrack.conf)
endif()

# the device program's button and HID-sensor helpers, float and fixed-point builds
add_executable(test_app app/test_app.c app/hal_fake.c)
target_link_libraries(test_app PRIVATE qtrack_app)
add_test(NAME unit_app COMMAND test_app)
add_executable(test_app_fixed app/test_app.c app/hal_fake.c)
target_link_libraries(test_app_fixed PRIVATE qtrack_app_fixed)
add_test(NAME unit_app_fixed COMMAND test_app_fixed)
