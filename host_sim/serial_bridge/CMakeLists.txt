# mpic_serial_bridge: LCM <-> a serial line carrying LCM datagrams in CRC-checked COBS frames
# (docs/link.md), so that a board (or QEMU's emulated UART) is one more LCM peer.
#   serial_bridge.cpp  class SerialBridge (serial_bridge.hpp): the relay and open_line()
add_library(mpic_serial_bridge_lib STATIC serial_bridge.cpp)
target_include_directories(mpic_serial_bridge_lib PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(mpic_serial_bridge_lib PUBLIC mpic::model mpic::lcmtypes_cpp)
mpic_target_warnings(mpic_serial_bridge_lib)

add_executable(mpic_serial_bridge main.cpp)
target_link_libraries(mpic_serial_bridge PRIVATE mpic_serial_bridge_lib mpic::host_cli)
mpic_target_warnings(mpic_serial_bridge)
