# libFuzzer target for the frame decoder and the reassembler (clang only: configure with CC=clang CXX=clang++
# -DHAPTICSIM_FUZZ=ON). tools/ci.d/10-protocol.sh builds and runs it briefly on every CI run.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "HAPTICSIM_FUZZ needs clang (libFuzzer); protocol fuzz target skipped")
  return()
endif()
add_executable(protocol_fuzz fuzz_frames.cpp)
target_link_libraries(protocol_fuzz PRIVATE hapticsim_protocol hapticsim_warnings)
target_compile_options(protocol_fuzz PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -g -O1)
target_link_options(protocol_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
