# The firmware's host process (docs/hil.md): the control loop of the target
# (firmware/include/mpic/loop/) with an LCM adapter.
#   mpic_firmware_node_lib
#     firmware_node.cpp   class FirmwareNode (firmware_node.hpp): handlers, tick and
#                         publication, telemetry timing
#     process_loops.cpp   its lockstep and realtime process loops
#     node_codec.cpp      LCM messages <-> the loop's structs (node_codec.hpp)
#     loop_port.cpp       the loops behind one run-time interface (loop_port.hpp), picked by
#                         (scalar, N, NV); the instantiations, one translation unit each to
#                         compile in parallel: loop_port_fixed_n2..n6.cpp (Fixed<25>, 2..6
#                         joints x 0..2 virtual end-points), loop_port_float.cpp and
#                         loop_port_double.cpp ((3, 1) and (6, 1))
#     command_line.cpp    mpic_firmware_node's command line (command_line.hpp)
#   mpic_firmware_node    the executable (main.cpp)
add_library(mpic_firmware_node_lib STATIC
  firmware_node.cpp process_loops.cpp node_codec.cpp command_line.cpp loop_port.cpp
  loop_port_fixed_n2.cpp loop_port_fixed_n3.cpp loop_port_fixed_n4.cpp loop_port_fixed_n5.cpp
  loop_port_fixed_n6.cpp loop_port_float.cpp loop_port_double.cpp)
target_include_directories(mpic_firmware_node_lib PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(mpic_firmware_node_lib
  PUBLIC mpic::model mpic::lcmtypes_cpp mpic::host_shapes PRIVATE mpic::host_cli)
mpic_target_warnings(mpic_firmware_node_lib)

add_executable(mpic_firmware_node main.cpp)
target_link_libraries(mpic_firmware_node PRIVATE mpic_firmware_node_lib mpic::host_cli)
mpic_target_warnings(mpic_firmware_node)
