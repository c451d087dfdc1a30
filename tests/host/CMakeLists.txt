# Host tool tests: the CLI end to end, and a mutation fuzzer over the CSV reader.
add_test(NAME host_cli_integrate
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_integrate.py $<TARGET_FILE:qtrack>)

add_executable(test_csv test_csv.c)
target_compile_definitions(test_csv PRIVATE _POSIX_C_SOURCE=200809L)
target_link_libraries(test_csv PRIVATE qtrack_host)
add_test(NAME host_csv_fuzz COMMAND test_csv 3000 WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

# every command's help page and numeric options (docs/host.md), and the device's reasons for
# refusing an upload printed by the tool
add_test(NAME host_cli_options
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_options.py $<TARGET_FILE:qtrack>
                 $<TARGET_FILE:qtrack-sim-board>)
add_test(NAME host_upload_errors
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_upload_errors.py $<TARGET_FILE:qtrack>
                 $<TARGET_FILE:qtrack-sim-board>)

# bad input from a hostile user: each case of issue 16 (crashes, lost data, hangs, silent
# wrong results, unclear messages)
add_test(NAME host_bad_input
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_bad_input.py $<TARGET_FILE:qtrack>
                 $<TARGET_FILE:qtrack-sim-board>)
set_tests_properties(host_bad_input PROPERTIES TIMEOUT 600)

# a simulated board that stays up between commands (qtrack sim-device)
add_test(NAME host_sim_device
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_sim_device.py $<TARGET_FILE:qtrack>)
set_tests_properties(host_sim_device PROPERTIES TIMEOUT 300)

# the guided range-of-motion session (qtrack learn -d DEVICE --session shoulder) against a
# persistent simulated board
add_test(NAME host_session
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_session.py $<TARGET_FILE:qtrack>)
set_tests_properties(host_session PROPERTIES TIMEOUT 600)

# the device's sample log read back: qtrack download against the live stream and the flash image
add_test(NAME host_download
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_download.py $<TARGET_FILE:qtrack>)
set_tests_properties(host_download PROPERTIES TIMEOUT 300)

# quaternion frames along curves against closed forms
add_test(NAME host_calibration
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_calibration.py $<TARGET_FILE:qtrack>
                 $<TARGET_FILE:qtrack-sim-board>)
add_test(NAME host_cli_frame
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_frame.py $<TARGET_FILE:qtrack>)

add_test(NAME host_cli_sim
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_sim.py $<TARGET_FILE:qtrack>)
# real recordings, carried in tests/data and unpacked into the build tree by the data_unpack
# fixture (tests/CMakeLists.txt)
add_test(NAME host_cli_sim_replay
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_sim.py $<TARGET_FILE:qtrack>
                 --replay ${QTRACK_TEST_DATA}/shoulder)

add_test(NAME host_limits
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_limits.py $<TARGET_FILE:qtrack>)
add_test(NAME host_limits_loso
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_limits.py $<TARGET_FILE:qtrack>
                 --loso ${QTRACK_TEST_DATA}/shoulder)
add_test(NAME host_limits_margin
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_limits.py $<TARGET_FILE:qtrack>
                 --margin ${QTRACK_TEST_DATA}/shoulder $<TARGET_FILE:bench_margin>)

add_test(NAME host_descriptor
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_descriptor.py $<TARGET_FILE:qtrack>
                 ${PROJECT_SOURCE_DIR}/include/qtrack/proto.h)

add_test(NAME host_fusion_broad
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_fusion_broad.py $<TARGET_FILE:qtrack>
                 ${QTRACK_TEST_DATA}/broad)
set_tests_properties(host_cli_sim_replay host_limits_loso host_limits_margin host_fusion_broad PROPERTIES FIXTURES_REQUIRED test_data)

add_test(NAME host_magcal
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_magcal.py $<TARGET_FILE:qtrack>)

add_test(NAME host_sim_board
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_sim_board.py $<TARGET_FILE:qtrack>
                 $<TARGET_FILE:qtrack-sim-board>)

# the integer path of the device program through the same end-to-end checks
add_test(NAME host_sim_board_fixed
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_sim_board.py $<TARGET_FILE:qtrack>
                 $<TARGET_FILE:qtrack-sim-board-fixed>)

add_test(NAME host_demo COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_demo.py $<TARGET_FILE:qtrack>)

add_test(NAME host_plot COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_plot.py $<TARGET_FILE:qtrack>)

# the bare-metal board images under qemu-system-arm against this build (make test builds
# the images first, from their presets)
set(QTRACK_BOARD_BUILD_DIR ${PROJECT_SOURCE_DIR}/build CACHE PATH "Where the board presets build (build/<preset>)")
add_test(NAME host_qemu_mps2_an386
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_qemu_board.py $<TARGET_FILE:qtrack>
                 $<TARGET_FILE:qtrack-sim-board>
                 ${QTRACK_BOARD_BUILD_DIR}/qemu-mps2-an386/boards/qemu/mps2-an386/qtrack-mps2-an386.elf mps2-an386 float)
add_test(NAME host_qemu_microbit
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_qemu_board.py $<TARGET_FILE:qtrack>
                 $<TARGET_FILE:qtrack-sim-board-fixed>
                 ${QTRACK_BOARD_BUILD_DIR}/qemu-microbit/boards/qemu/microbit/qtrack-microbit.elf microbit fixed)
# the QEMU images' sample logs read back over their UARTs (tests/host/test_download.py)
add_test(NAME host_download_qemu_mps2_an386
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_download.py $<TARGET_FILE:qtrack> qemu
                 $<TARGET_FILE:qtrack-sim-board>
                 ${QTRACK_BOARD_BUILD_DIR}/qemu-mps2-an386/boards/qemu/mps2-an386/qtrack-mps2-an386.elf mps2-an386)
add_test(NAME host_download_qemu_microbit
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_download.py $<TARGET_FILE:qtrack> qemu
                 $<TARGET_FILE:qtrack-sim-board-fixed>
                 ${QTRACK_BOARD_BUILD_DIR}/qemu-microbit/boards/qemu/microbit/qtrack-microbit.elf microbit)
set_tests_properties(host_download_qemu_mps2_an386 host_download_qemu_microbit PROPERTIES TIMEOUT 300)

# the tool's byte-stream links end to end (test_link.py): ten minutes of 1 kHz samples from
# the simulated board and from the micro:bit image over QEMU's pty, and faults through a relay
# in front of the mps2-an386 image (an upload killed halfway, reports spoiled on the wire)
add_test(NAME host_link_sim
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_link.py $<TARGET_FILE:qtrack>
                 $<TARGET_FILE:qtrack-sim-board> sim)
add_test(NAME host_link_qemu_microbit
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_link.py $<TARGET_FILE:qtrack>
                 $<TARGET_FILE:qtrack-sim-board> qemu
                 ${QTRACK_BOARD_BUILD_DIR}/qemu-microbit/boards/qemu/microbit/qtrack-microbit.elf microbit)
add_test(NAME host_link_faults
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_link.py $<TARGET_FILE:qtrack>
                 $<TARGET_FILE:qtrack-sim-board> faults
                 ${QTRACK_BOARD_BUILD_DIR}/qemu-mps2-an386/boards/qemu/mps2-an386/qtrack-mps2-an386.elf mps2-an386)

# qtrack flash against a stand-in dfu-util, with the Black Pill image make test builds
add_test(NAME host_flash
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_flash.py $<TARGET_FILE:qtrack>
                 ${QTRACK_BOARD_BUILD_DIR}/blackpill-f411/boards/blackpill-f411/qtrack-blackpill-f411.bin)

# the Linux board's gadget script and start-up (boards/sbc, tools/sbc-gadget.sh)
if(TARGET qtrack-sbc)
  add_test(NAME host_sbc
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_sbc.py $<TARGET_FILE:qtrack> $<TARGET_FILE:qtrack-sbc>
                   ${PROJECT_SOURCE_DIR}/tools/sbc-gadget.sh)
endif()
# a hang (a link that never answers) fails in minutes, not at ctest's 25-minute default
set_tests_properties(host_link_sim host_link_qemu_microbit host_link_faults PROPERTIES TIMEOUT 600)

# The longest tests start first (ctest -j2 in a fresh clone has no timing of its own yet), so
# that two cores stay busy to the end instead of waiting on one long test started last.
set_tests_properties(host_link_qemu_microbit PROPERTIES COST 1000)
set_tests_properties(host_calibration host_download host_cli_options PROPERTIES COST 500)
set_tests_properties(host_limits host_bad_input host_link_sim PROPERTIES COST 200)

# qtrack view in a real browser (headless chromium over DevTools): the drawn axes, the ball's
# point, the model's boundary and the inside/outside state measured from the screenshot's
# pixels; junk from a second page; the recording; the README's screenshot (build/.../view.png)
add_test(NAME host_view_page
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_view_page.py $<TARGET_FILE:qtrack>
                 $<TARGET_FILE:qtrack-sim-board> ${CMAKE_CURRENT_BINARY_DIR}/view)
set_tests_properties(host_view_page PROPERTIES TIMEOUT 300)
# the page's messages (RFC 4648 vectors, malformed and randomly edited messages) and the model's
# boundary (closed, ray-cast consistent, its volume the model's share of rotation space)
add_executable(test_view test_view.c)
target_link_libraries(test_view PRIVATE qtrack_host)
target_include_directories(test_view PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit)
add_test(NAME host_view COMMAND test_view 20000)

# two devices, one joint: qtrack stream -d REF -d MOV --relative against two simulated boards
# replaying real thorax and arm motion (tests/data/segments), a trunk turn, a board that dies
add_test(NAME host_relative
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_relative.py $<TARGET_FILE:qtrack>
                 $<TARGET_FILE:qtrack-sim-board> ${QTRACK_TEST_DATA}/segments)
set_tests_properties(host_relative PROPERTIES TIMEOUT 300 FIXTURES_REQUIRED test_data)

# one board, two IMUs: the device's relative pose and its check (a trunk turn, an arm raise, the
# thorax IMU pulled mid-stream), against scipy's inverse(thorax) x arm
add_test(NAME host_two_imu
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_two_imu.py $<TARGET_FILE:qtrack>
                 $<TARGET_FILE:qtrack-sim-board>)
set_tests_properties(host_two_imu PROPERTIES TIMEOUT 300)
