# The control loop (mpic/loop/, header-only) in cross builds: the fixed-point tick, the serial
# link's layers (mpic/link/) and the binary64 <-> Q conversions compiled for the target CPU,
# and a check that they reference no soft-float helper (integer-only).
add_library(mpic_loop_tick_check OBJECT loop_tick_check.cpp)
target_link_libraries(mpic_loop_tick_check PRIVATE mpic::model)
mpic_target_warnings(mpic_loop_tick_check)
set(_stamp "${CMAKE_CURRENT_BINARY_DIR}/loop_tick_no_soft_float.stamp")
add_custom_command(
  OUTPUT "${_stamp}"
  COMMAND ${CMAKE_COMMAND} "-DNM=${CMAKE_NM}" "-DOBJECTS=$<TARGET_OBJECTS:mpic_loop_tick_check>"
          "-DSTAMP=${_stamp}" -P "${CMAKE_CURRENT_SOURCE_DIR}/check_soft_float.cmake"
  DEPENDS $<TARGET_OBJECTS:mpic_loop_tick_check> "${CMAKE_CURRENT_SOURCE_DIR}/check_soft_float.cmake"
  COMMENT "Checking the control loop's fixed-point tick for soft-float helpers"
  COMMAND_EXPAND_LISTS
  VERBATIM)
add_custom_target(mpic_loop_tick_no_soft_float ALL DEPENDS "${_stamp}")
