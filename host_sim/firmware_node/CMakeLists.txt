# The firmware's host process (issue 5, section 3; docs/hil.md): the control loop of the
# target (firmware/include/mpic/loop/) with an LCM adapter.
#   mpic_firmware_node_lib  class FirmwareNode (firmware_node.hpp) and the loops behind one
#                           run-time interface (loop_port.hpp): Fixed<25> for 2..6 joints x
#                           0..2 virtual end-points (one translation unit per joint count, to
#                           compile in parallel), float and double for (3, 1) and (6, 1)
#   mpic_firmware_node      the executable (main.cpp)
add_library(mpic_firmware_node_lib STATIC
  firmware_node.cpp
  loop_port_fixed_n2.cpp loop_port_fixed_n3.cpp loop_port_fixed_n4.cpp loop_port_fixed_n5.cpp
  loop_port_fixed_n6.cpp loop_port_float.cpp loop_port_double.cpp)
target_include_directories(mpic_firmware_node_lib PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(mpic_firmware_node_lib PUBLIC mpic::model mpic::lcmtypes_cpp)
mpic_target_warnings(mpic_firmware_node_lib)

add_executable(mpic_firmware_node main.cpp)
target_link_libraries(mpic_firmware_node PRIVATE mpic_firmware_node_lib)
mpic_target_warnings(mpic_firmware_node)
