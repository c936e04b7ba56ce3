# Host-in-the-loop processes: the plant simulator, the firmware's host process, and
# both in one process over memq:// (hil/).
add_subdirectory(plant)
add_subdirectory(firmware_node)
add_subdirectory(hil)
