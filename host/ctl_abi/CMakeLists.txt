# The controller's C ABI (mpic_ctl.h) as a shared library for the host tools: probe, accuracy
# and the firmware engine of ./tools/mpic sim (tools/mpic_ref/firmware.py loads it).
add_library(mpic_ctl SHARED mpic_ctl.cpp ctl_fixed.cpp ctl_float.cpp ctl_double.cpp)
target_link_libraries(mpic_ctl PRIVATE mpic::model)
target_include_directories(mpic_ctl PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
mpic_target_warnings(mpic_ctl)
