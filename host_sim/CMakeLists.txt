# Host-in-the-loop processes (issue 5): the plant simulator and the firmware's host process.
add_subdirectory(plant)
add_subdirectory(firmware_node)
