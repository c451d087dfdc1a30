# Unit tests mirror firmware/core: test_<module>.c for <module>.c.
# Reference vectors come from scipy at test time (tests/ref/quat_ref.py); the fixture
# regenerates them so that no generated file is committed.
add_compile_definitions(_POSIX_C_SOURCE=200809L)
set(QUAT_REF ${CMAKE_CURRENT_BINARY_DIR}/quat_ref.txt)
add_test(NAME ref_quat_scipy
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/ref/quat_ref.py -o ${QUAT_REF})
set_tests_properties(ref_quat_scipy PROPERTIES FIXTURES_SETUP quat_ref)

add_executable(test_quat test_quat.c)
target_link_libraries(test_quat PRIVATE qtrack_core)
add_test(NAME unit_quat COMMAND test_quat ${QUAT_REF})
set_tests_properties(unit_quat PROPERTIES FIXTURES_REQUIRED quat_ref)

add_executable(test_qfix test_qfix.c)
target_link_libraries(test_qfix PRIVATE qtrack_core)
add_test(NAME unit_qfix COMMAND test_qfix ${QUAT_REF})
set_tests_properties(unit_qfix PROPERTIES FIXTURES_REQUIRED quat_ref)

add_executable(test_tait test_tait.c)
target_link_libraries(test_tait PRIVATE qtrack_host)
add_test(NAME unit_tait COMMAND test_tait)

add_executable(test_sim_scenario test_sim_scenario.c)
target_link_libraries(test_sim_scenario PRIVATE qtrack_sim)
add_test(NAME unit_sim_scenario COMMAND test_sim_scenario)

add_executable(test_sim_sensor test_sim_sensor.c)
target_link_libraries(test_sim_sensor PRIVATE qtrack_sim)
add_test(NAME unit_sim_sensor COMMAND test_sim_sensor)

add_executable(test_crc test_crc.c)
target_link_libraries(test_crc PRIVATE qtrack_core)
add_test(NAME unit_crc COMMAND test_crc)

add_executable(test_qvol test_qvol.c)
target_link_libraries(test_qvol PRIVATE qtrack_sim)
add_test(NAME unit_qvol COMMAND test_qvol)

add_executable(test_proto test_proto.c)
target_link_libraries(test_proto PRIVATE qtrack_sim)
add_test(NAME unit_proto COMMAND test_proto)

add_executable(test_usbd test_usbd.c)
target_link_libraries(test_usbd PRIVATE qtrack_usb)
add_test(NAME unit_usbd COMMAND test_usbd)

add_executable(test_fusion test_fusion.c)
target_link_libraries(test_fusion PRIVATE qtrack_sim)
add_test(NAME unit_fusion COMMAND test_fusion 600)

# hal/imu drivers against a register-level fake of each chip fed by the simulator
add_executable(test_imu test_imu.c imu_fake.c)
target_link_libraries(test_imu PRIVATE qtrack_imu qtrack_sim)
add_test(NAME unit_imu COMMAND test_imu)

# the STM32F4 OTG_FS port against a fake register block (hal/stm32/otgfs.c)
add_executable(test_otgfs test_otgfs.c otgfs_fake.c ${PROJECT_SOURCE_DIR}/hal/stm32/otgfs.c)
target_compile_definitions(test_otgfs PRIVATE OTGFS_FAKE)
target_include_directories(test_otgfs PRIVATE ${PROJECT_SOURCE_DIR}/hal/stm32)
target_link_libraries(test_otgfs PRIVATE qtrack_usb qtrack_core)
add_test(NAME unit_otgfs COMMAND test_otgfs)

# the two-slot flash model store against a flash that loses power at any operation
add_executable(test_flashstore test_flashstore.c ${PROJECT_SOURCE_DIR}/hal/flashstore/flashstore.c)
target_include_directories(test_flashstore PRIVATE ${PROJECT_SOURCE_DIR}/hal/flashstore)
target_link_libraries(test_flashstore PRIVATE qtrack_core)
add_test(NAME unit_flashstore COMMAND test_flashstore)

# the Linux board (boards/sbc, hal/linux), where libgpiod is installed
if(TARGET qtrack_linux)
  add_executable(test_i2cdev test_imu.c imu_fake.c i2cdev_fake.c)
  target_compile_definitions(test_i2cdev PRIVATE IMU_VIA_I2CDEV)
  target_link_libraries(test_i2cdev PRIVATE qtrack_linux qtrack_imu qtrack_sim m)
  add_test(NAME unit_i2cdev COMMAND test_i2cdev)
  add_executable(test_hidg test_hidg.c hal_fake.c)
  target_link_libraries(test_hidg PRIVATE qtrack_linux qtrack_app)
  add_test(NAME unit_hidg COMMAND test_hidg)
  add_executable(test_sbc_conf test_sbc_conf.c)
  target_link_libraries(test_sbc_conf PRIVATE qtrack_linux)
  add_test(NAME unit_sbc_conf COMMAND test_sbc_conf ${PROJECT_SOURCE_DIR}/tools/qtrack.conf)
endif()

# the device program's button and HID-sensor helpers, float and fixed-point builds
add_executable(test_app test_app.c hal_fake.c)
target_link_libraries(test_app PRIVATE qtrack_app)
add_test(NAME unit_app COMMAND test_app)
add_executable(test_app_fixed test_app.c hal_fake.c)
target_link_libraries(test_app_fixed PRIVATE qtrack_app_fixed)
add_test(NAME unit_app_fixed COMMAND test_app_fixed)
