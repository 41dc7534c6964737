cmake_minimum_required(VERSION 3.25)
project(hapticsim VERSION 0.1.0 LANGUAGES C CXX ASM)

# Which build this is: "host" (native: host simulator, firmware core on the host, tests, benchmarks)
# or a firmware board ("qemu-mps2-an386", "stm32g474"), selected by the presets.
set(HAPTICSIM_TARGET "host" CACHE STRING "host | qemu-mps2-an386 | stm32g474")
option(HAPTICSIM_WERROR "Treat warnings as errors" ON)
option(HAPTICSIM_BENCHMARKS "Build the benchmark targets" ON)
option(HAPTICSIM_FUZZ "Build libFuzzer targets (clang only)" OFF)
# Restrict the build to some components (paths relative to the project root, e.g. "protocol;host/mesh").
# Empty means all. Lets one part be built and tested while another is half-written.
set(HAPTICSIM_COMPONENTS "" CACHE STRING "Components to build (empty: all)")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Warnings every target of the project links to (third-party headers come in as SYSTEM).
add_library(hapticsim_warnings INTERFACE)
target_compile_options(hapticsim_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Wdouble-promotion
  -Wcast-align -Wnull-dereference -Wimplicit-fallthrough
  $<$<COMPILE_LANGUAGE:CXX>:-Wnon-virtual-dtor -Wold-style-cast>
  $<$<BOOL:${HAPTICSIM_WERROR}>:-Werror>)

# The command-line contract of the C++ programs (--help, one-line usage errors, exit 2): header only.
add_library(hapticsim_cli INTERFACE)
target_include_directories(hapticsim_cli INTERFACE ${PROJECT_SOURCE_DIR}/host/cli/include)

# Directories of components. Each has its own CMakeLists.txt; a component that is not there yet is skipped.
# hapticsim_component_wanted(DIR OUT): whether DIR (relative to the project root) is part of this build, for a
# target that links one configured later (the native board links host/transport, configured after firmware/).
function(hapticsim_component_wanted rel out)
  set(wanted TRUE)
  if(HAPTICSIM_COMPONENTS)
    set(wanted FALSE)
    foreach(c IN LISTS HAPTICSIM_COMPONENTS)
      # A listed component brings its parents' dispatch files and everything below it.
      string(FIND "${c}/" "${rel}/" at_parent)
      string(FIND "${rel}/" "${c}/" at_child)
      if(at_parent EQUAL 0 OR at_child EQUAL 0)
        set(wanted TRUE)
      endif()
    endforeach()
  endif()
  if(NOT EXISTS "${PROJECT_SOURCE_DIR}/${rel}/CMakeLists.txt")
    set(wanted FALSE)
  endif()
  set(${out} ${wanted} PARENT_SCOPE)
endfunction()

function(hapticsim_add_component dir)
  if(NOT EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt")
    return()
  endif()
  file(RELATIVE_PATH rel "${PROJECT_SOURCE_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/${dir}")
  hapticsim_component_wanted("${rel}" wanted)
  if(NOT wanted)
    return()
  endif()
  add_subdirectory(${dir})
endfunction()

if(HAPTICSIM_TARGET STREQUAL "host")
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  include(cmake/HapticsimBuildSpeed.cmake)
  if(HAPTICSIM_BENCHMARKS)
    find_package(benchmark REQUIRED)
  endif()
  hapticsim_add_component(protocol)
  hapticsim_add_component(firmware)
  hapticsim_add_component(host)
else()
  # Cross builds carry only the firmware (and the protocol headers it includes).
  hapticsim_add_component(protocol)
  hapticsim_add_component(firmware)
endif()
