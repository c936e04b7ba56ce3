# The firmware's host process (docs/hil.md): the control loop of the target
# (firmware/include/mpic/loop/) with an LCM adapter.
#   mpic_firmware_node_lib
#     firmware_node.cpp   class FirmwareNode (firmware_node.hpp): handlers, tick and
#                         publication, telemetry timing
#     process_loops.cpp   its lockstep, realtime and triggered process loops
#     node_codec.cpp      LCM messages <-> the loop's structs (node_codec.hpp)
#     loop_port.cpp       the loops behind one run-time interface (loop_port.hpp), picked by
#                         (scalar, N, NV); the instantiations of every shape (2..6 joints x
#                         0..2 virtual end-points) for fixed, float and double, one generated
#                         translation unit per (scalar, N) to compile in parallel
#                         (loop_port_instances.cpp.in -> build tree loop_port_SCALAR_nN.cpp)
#     command_line.cpp    mpic_firmware_node's command line (command_line.hpp)
#   mpic_firmware_node    the executable (main.cpp)
set(mpic_loop_port_instances "")
foreach(MPIC_LOOP_SCALAR IN ITEMS fixed float double)
  string(SUBSTRING "${MPIC_LOOP_SCALAR}" 0 1 first)
  string(SUBSTRING "${MPIC_LOOP_SCALAR}" 1 -1 rest)
  string(TOUPPER "${first}" first)
  set(MPIC_LOOP_KIND "k${first}${rest}")  # host::ScalarKind::kFixed, kFloat, kDouble
  foreach(MPIC_LOOP_JOINTS RANGE 2 6)
    set(unit "${CMAKE_CURRENT_BINARY_DIR}/loop_port_${MPIC_LOOP_SCALAR}_n${MPIC_LOOP_JOINTS}.cpp")
    configure_file(loop_port_instances.cpp.in "${unit}" @ONLY)
    list(APPEND mpic_loop_port_instances "${unit}")
  endforeach()
endforeach()
add_library(mpic_firmware_node_lib STATIC
  firmware_node.cpp process_loops.cpp node_codec.cpp command_line.cpp loop_port.cpp
  ${mpic_loop_port_instances})
target_include_directories(mpic_firmware_node_lib PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(mpic_firmware_node_lib
  PUBLIC mpic::model mpic::lcmtypes_cpp mpic::host_shapes mpic::host_rt PRIVATE mpic::host_cli)
mpic_target_warnings(mpic_firmware_node_lib)

add_executable(mpic_firmware_node main.cpp)
target_link_libraries(mpic_firmware_node PRIVATE mpic_firmware_node_lib mpic::host_cli)
mpic_target_warnings(mpic_firmware_node)
