# Host programs' shared code and the controller's C ABI (host builds only):
#   shapes/   mpic_host_shapes (header-only): the one mapping from a run-time shape
#             (scalar, joints, virtual end-points) to a program's compile-time instantiations,
#             used by the C ABI (ctl_abi/) and the firmware node (host_sim/firmware_node/)
#   cli/      mpic_host_cli: the command-line parser of mpic_plant, mpic_firmware_node, mpic_hil
#   rt/       mpic_host_rt: real-time settings of mpic_plant and mpic_firmware_node (SCHED_FIFO,
#             CPU affinity, mlockall, timer slack), applied where permitted
#   ctl_abi/  libmpic_ctl.so for the Python tools (not in sanitizer builds: nothing there
#             loads it; the controller runs under the sanitizers in tests/cpp)
add_library(mpic_host_shapes INTERFACE)
add_library(mpic::host_shapes ALIAS mpic_host_shapes)
target_include_directories(mpic_host_shapes INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/shapes")
target_link_libraries(mpic_host_shapes INTERFACE mpic::model)

add_library(mpic_host_cli STATIC cli/args.cpp)
add_library(mpic::host_cli ALIAS mpic_host_cli)
target_include_directories(mpic_host_cli PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/cli")
target_compile_features(mpic_host_cli PUBLIC cxx_std_17)
mpic_target_warnings(mpic_host_cli)

add_library(mpic_host_rt STATIC rt/realtime.cpp)
add_library(mpic::host_rt ALIAS mpic_host_rt)
target_include_directories(mpic_host_rt PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/rt")
target_compile_features(mpic_host_rt PUBLIC cxx_std_17)
mpic_target_warnings(mpic_host_rt)

if(NOT MPIC_SANITIZE)
  add_subdirectory(ctl_abi)
endif()
