# mpic_hil: plant + firmware node in one process on memq:// (lockstep), for machines where the
# launcher cannot make a private network namespace.
#   fault_link.cpp  the seeded fault link between the plant and the node (mpic_hil --faults)
add_executable(mpic_hil main.cpp fault_link.cpp)
target_link_libraries(mpic_hil PRIVATE mpic_plant_lib mpic_firmware_node_lib mpic::host_cli)
mpic_target_warnings(mpic_hil)
