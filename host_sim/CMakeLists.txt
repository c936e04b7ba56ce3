# Host-in-the-loop processes: the plant simulator, the firmware's host process, both in one
# process over memq:// (hil/), and the bridge between LCM and a board's serial line
# (serial_bridge/).
add_subdirectory(plant)
add_subdirectory(firmware_node)
add_subdirectory(hil)
add_subdirectory(serial_bridge)
