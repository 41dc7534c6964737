# protocol_frame_table: the worst-case frame-bit table of frame_timing.hpp for the Python bus-load report.
# The committed table must be what the tool prints (also checked by tools/ci.d/10-protocol.sh).
add_executable(protocol_frame_table frame_table.cpp)
target_link_libraries(protocol_frame_table PRIVATE hapticsim_protocol hapticsim_warnings)
add_test(NAME protocol_frame_table_fresh
  COMMAND protocol_frame_table --check ${PROJECT_SOURCE_DIR}/protocol/generated/frame_bits.json)
