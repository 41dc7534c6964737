# The host "board": the firmware application layer built natively, with its GoogleTest tests, for unit
# tests under the sanitizers and for software-in-the-loop through the virtual bus.
if(NOT TARGET hapticsim_fw_app)
  add_subdirectory(${PROJECT_SOURCE_DIR}/firmware/app ${CMAKE_BINARY_DIR}/firmware/app)
endif()
