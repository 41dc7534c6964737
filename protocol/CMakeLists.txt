# protocol/: the CAN message set. The C++ codec is header-only (generated from spec/messages.yaml by
# generator/generate.py) and is shared by the firmware and the host, as is the frame-time model
# (include/protocol/frame_timing.hpp) that the virtual bus, the host and the bus-load report use.
add_library(hapticsim_protocol INTERFACE)
target_include_directories(hapticsim_protocol INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(hapticsim_protocol INTERFACE cxx_std_20)

if(HAPTICSIM_TARGET STREQUAL "host")
  add_subdirectory(tests)
  add_subdirectory(tools)
  if(HAPTICSIM_BENCHMARKS)
    add_subdirectory(bench)
  endif()
  if(HAPTICSIM_FUZZ)
    add_subdirectory(fuzz)
  endif()
endif()
