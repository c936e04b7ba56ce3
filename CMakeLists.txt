# MPIC firmware: Multi-Point Impedance Control (Tsuji, Jazidie, Kaneko 1996).
# Configure through the presets (CMakePresets.json); ./tools/mpic build does it for you.
cmake_minimum_required(VERSION 3.25)  # Debian bookworm's CMake
project(MPIC VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(MPIC_WARNINGS_AS_ERRORS "Treat compiler warnings of MPIC targets as errors" ON)
option(MPIC_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# Tests run on the host only: a cross build (cortex-m* presets) is tested from the host build,
# whose tests/target/ runs the cross images under QEMU.
if(CMAKE_CROSSCOMPILING)
  set(MPIC_BUILD_TESTS_DEFAULT OFF)
else()
  set(MPIC_BUILD_TESTS_DEFAULT ON)
endif()
option(MPIC_BUILD_TESTS "Build the host tests (GoogleTest, CTest)" ${MPIC_BUILD_TESTS_DEFAULT})
if(CMAKE_CROSSCOMPILING AND MPIC_BUILD_TESTS)
  message(FATAL_ERROR "MPIC_BUILD_TESTS is for host builds; the host build's tests/target/ "
                      "tests the cross images")
endif()

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
include(Warnings)   # mpic_target_warnings(<target>)
include(Sanitizers) # applies MPIC_SANITIZE to the whole build

# The fuzz preset: libFuzzer targets of the image's parsers (clang, ASan, UBSan), nothing else.
option(MPIC_FUZZ "Build only the libFuzzer targets (tests/fuzz/; clang)" OFF)
if(MPIC_FUZZ)
  add_library(mpic_model INTERFACE)
  add_library(mpic::model ALIAS mpic_model)
  target_include_directories(mpic_model INTERFACE "${PROJECT_SOURCE_DIR}/firmware/include")
  add_subdirectory(tests/fuzz)
  return()
endif()

# The pure, templated control core (no I/O, no heap); the benchmark kernels; in cross builds
# the board port and its image (firmware/board/).
add_subdirectory(firmware)
# Host adapters of the core (host/): the shape dispatch and the command-line parser shared by
# the host programs, and the controller's C ABI for the host tools (probe, accuracy,
# sim --engine firmware load it from the host preset). The C ABI is not in the sanitizer
# build: nothing there loads it, and the controller itself runs under the sanitizers in
# tests/cpp.
# Host-in-the-loop: the LCM messages (lcm-gen into the build tree, lcmtypes/), the plant
# simulator and the firmware's host process (host_sim/).
if(NOT CMAKE_CROSSCOMPILING)
  add_subdirectory(host)
  add_subdirectory(lcmtypes)
  add_subdirectory(host_sim)
endif()

if(MPIC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
  add_subdirectory(tests/target)  # the cross images under QEMU (built by the cortex-m* presets)
endif()
