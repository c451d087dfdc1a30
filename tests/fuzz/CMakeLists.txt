# Parser fuzzing: a short replay in every build (ctest), the libFuzzer target with the
# `fuzz` preset (clang).
if(QTRACK_LIBFUZZER)
  add_executable(fuzz_proto fuzz_proto.c)
  target_compile_definitions(fuzz_proto PRIVATE QTRACK_LIBFUZZER)
  target_compile_options(fuzz_proto PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_proto PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_proto PRIVATE qtrack_core)
else()
  add_executable(fuzz_proto_replay fuzz_proto.c)
  target_link_libraries(fuzz_proto_replay PRIVATE qtrack_core)
  add_test(NAME fuzz_proto_replay COMMAND fuzz_proto_replay 200000)
endif()
