# The QEMU mps2-an386 image (Cortex-M4F): semihosting console and exit status, SysTick 10 kHz, UART0 and UART1;
# its bench scenarios (cycles, trace) come from firmware/bench.
# Run:  qemu-system-arm -M mps2-an386 -nographic -nic none -icount shift=0 \
#         -semihosting-config enable=on,target=native,arg=selftest -kernel hapticsim_fw_qemu.elf
if(NOT TARGET hapticsim_fw_app)
  add_subdirectory(${PROJECT_SOURCE_DIR}/firmware/app ${CMAKE_BINARY_DIR}/firmware/app)
endif()
add_subdirectory(${PROJECT_SOURCE_DIR}/firmware/board/cortex_m ${CMAKE_BINARY_DIR}/firmware/board/cortex_m)
add_subdirectory(${PROJECT_SOURCE_DIR}/firmware/bench ${CMAKE_BINARY_DIR}/firmware/bench)

add_executable(hapticsim_fw_qemu
  board.cpp
  cmsdk_uart.cpp
  main.cpp
  semihosting.cpp
  vectors.cpp
  $<TARGET_OBJECTS:hapticsim_cortex_m>
  $<TARGET_OBJECTS:hapticsim_fw_bench>
)
target_include_directories(hapticsim_fw_qemu PRIVATE ${PROJECT_SOURCE_DIR}/firmware/board)
target_link_libraries(hapticsim_fw_qemu PRIVATE hapticsim_fw_app hapticsim_core hapticsim_warnings)
hapticsim_firmware_image(hapticsim_fw_qemu ${CMAKE_CURRENT_SOURCE_DIR}/mps2_an386.ld)
