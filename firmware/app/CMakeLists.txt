# The portable firmware application layer (not the contact core): safety limits, watchdog, state machine,
# registers, heartbeat, the fast-loop scheduler and the actuator output stage. Built for every firmware
# target from the board directories (board/<target>/CMakeLists.txt add it), and tested on the host.

# Build-time feature switches ("leave out what a scene does not need"). fw_report.py builds the QEMU image
# with each one off to print its cost in flash and RAM.
option(HAPTICSIM_FEATURE_CUTTING "Cut-threshold detection ([0112])" ON)
option(HAPTICSIM_FEATURE_PUSH_FACE "Push-face contact technique" ON)
option(HAPTICSIM_FEATURE_SHRINK_FACE "Shrink-face contact technique" ON)
option(HAPTICSIM_FEATURE_FRICTION "Friction in the haptic force" ON)
option(HAPTICSIM_FEATURE_SECOND_TOOL "A second tool channel" OFF)

add_library(hapticsim_fw_features INTERFACE)
foreach(feature CUTTING PUSH_FACE SHRINK_FACE FRICTION SECOND_TOOL)
  if(HAPTICSIM_FEATURE_${feature})
    target_compile_definitions(hapticsim_fw_features INTERFACE HAPTICSIM_FEATURE_${feature}=1)
  else()
    target_compile_definitions(hapticsim_fw_features INTERFACE HAPTICSIM_FEATURE_${feature}=0)
  endif()
endforeach()

add_library(hapticsim_fw_app STATIC
  build_info.cpp
  firmware_app.cpp
  host_watchdog.cpp
  output_stage.cpp
  patch_contact_engine.cpp
  registers.cpp
  self_test.cpp
)
target_link_libraries(hapticsim_fw_app PUBLIC hapticsim_core hapticsim_fw_features PRIVATE hapticsim_warnings)
# The board's contract (states, commands, faults, registers) is the protocol's generated headers, needed even
# when protocol/ is not a component of this build.
target_include_directories(hapticsim_fw_app PUBLIC ${PROJECT_SOURCE_DIR}/protocol/include)
target_compile_features(hapticsim_fw_app PUBLIC cxx_std_20)

# The bus glue needs the generated protocol codec; without protocol/ in the build (a partial
# HAPTICSIM_COMPONENTS list) the app is built without it.
if(TARGET hapticsim_protocol)
  target_sources(hapticsim_fw_app PRIVATE bus_endpoint.cpp patch_download.cpp pose_sample.cpp uart_frame_link.cpp)
  target_link_libraries(hapticsim_fw_app PUBLIC hapticsim_protocol)
  target_compile_definitions(hapticsim_fw_app PUBLIC HAPTICSIM_HAVE_PROTOCOL=1)
endif()

# Build id: the first 32 bits of a hash over the source revision (when this is a git checkout) and the
# feature switches, so two images that behave differently report different ids.
set(_hapticsim_rev "unknown")
find_package(Git QUIET)
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                  OUTPUT_VARIABLE _hapticsim_rev OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
endif()
string(SHA1 _hapticsim_hash "${_hapticsim_rev};${HAPTICSIM_TARGET};${HAPTICSIM_FEATURE_CUTTING};${HAPTICSIM_FEATURE_PUSH_FACE};${HAPTICSIM_FEATURE_SHRINK_FACE};${HAPTICSIM_FEATURE_FRICTION};${HAPTICSIM_FEATURE_SECOND_TOOL}")
string(SUBSTRING "${_hapticsim_hash}" 0 8 _hapticsim_id)
math(EXPR _hapticsim_version "(${PROJECT_VERSION_MAJOR} << 16) | (${PROJECT_VERSION_MINOR} << 8) | ${PROJECT_VERSION_PATCH}")
set_source_files_properties(build_info.cpp PROPERTIES COMPILE_DEFINITIONS
  "HAPTICSIM_BUILD_ID=0x${_hapticsim_id}u;HAPTICSIM_FW_VERSION=${_hapticsim_version}u")
set(HAPTICSIM_FW_BUILD_ID "0x${_hapticsim_id}" CACHE INTERNAL "Build id of the firmware image")

if(HAPTICSIM_TARGET STREQUAL "host")
  add_subdirectory(tests)
endif()
