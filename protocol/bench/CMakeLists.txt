# Codec benchmarks (run by hand, never by ctest): build/<dir>/protocol/bench/protocol_bench
add_executable(protocol_bench bench_codec.cpp)
target_link_libraries(protocol_bench PRIVATE hapticsim_protocol hapticsim_warnings)
