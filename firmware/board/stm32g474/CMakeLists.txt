# The STM32G474 actuator-board image: ELF, HEX and BIN, the image layout checked after every link, and a
# `flash` target for an SWD probe (openocd, Debian's board file for the NUCLEO-G474RE).
if(NOT TARGET hapticsim_fw_app)
  add_subdirectory(${PROJECT_SOURCE_DIR}/firmware/app ${CMAKE_BINARY_DIR}/firmware/app)
endif()
add_subdirectory(${PROJECT_SOURCE_DIR}/firmware/board/cortex_m ${CMAKE_BINARY_DIR}/firmware/board/cortex_m)

add_executable(hapticsim_fw_stm32g474
  board.cpp
  clock.cpp
  encoders.cpp
  fdcan.cpp
  gpio.cpp
  main.cpp
  motor_pwm.cpp
  tick_timer.cpp
  vectors.cpp
  $<TARGET_OBJECTS:hapticsim_cortex_m>
)
target_include_directories(hapticsim_fw_stm32g474 PRIVATE ${PROJECT_SOURCE_DIR}/firmware/board)
target_link_libraries(hapticsim_fw_stm32g474 PRIVATE hapticsim_fw_app hapticsim_core hapticsim_warnings)
hapticsim_firmware_image(hapticsim_fw_stm32g474 ${CMAKE_CURRENT_SOURCE_DIR}/stm32g474.ld)

find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(_elf $<TARGET_FILE:hapticsim_fw_stm32g474>)
set(_dir $<TARGET_FILE_DIR:hapticsim_fw_stm32g474>)
add_custom_command(TARGET hapticsim_fw_stm32g474 POST_BUILD
  COMMAND ${CMAKE_OBJCOPY} -O ihex ${_elf} ${_dir}/hapticsim_fw_stm32g474.hex
  COMMAND ${CMAKE_OBJCOPY} -O binary ${_elf} ${_dir}/hapticsim_fw_stm32g474.bin
  # Reset vector and initial stack pointer inside the right regions, every vector in flash, the fast loop's
  # code in CCM SRAM: a layout mistake fails the build instead of bricking a board (or slowing its tick).
  COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/firmware/tools/check_image.py ${_elf}
          --flash 0x08000000:0x80000 --ram 0x20000000:0x18000 --vectors 118
          --fast 0x10000000:0x8000 --fast-symbol FirmwareApp4tick --fast-symbol PatchContactEngine4step --fast-symbol method600_tick
          --fast-symbol track_contact
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/hapticsim_fw_stm32g474.hex ${CMAKE_CURRENT_BINARY_DIR}/hapticsim_fw_stm32g474.bin
  VERBATIM)

# Flashing through an SWD probe (ST-LINK on the NUCLEO-G474RE): `cmake --build <dir> --target flash`.
add_custom_target(flash
  COMMAND openocd -f board/st_nucleo_g4.cfg -c "program ${_elf} verify reset exit"
  DEPENDS hapticsim_fw_stm32g474
  USES_TERMINAL VERBATIM)
