# The controller's C ABI (mpic_ctl.h) as a shared library for the host tools: probe, accuracy
# and the firmware engine of ./tools/mpic sim (tools/mpic_ref/firmware.py loads it).
#   mpic_ctl.cpp                          the C functions; mpic_ctl_create's shape dispatch
#   ctl_fixed.cpp ctl_float.cpp ctl_double.cpp   the controllers of one scalar each (ctl_impl.hpp)
# --no-undefined: a shape that ctl_base.hpp lists but no translation unit instantiates fails
# the link instead of the library's load.
add_library(mpic_ctl SHARED mpic_ctl.cpp ctl_fixed.cpp ctl_float.cpp ctl_double.cpp)
target_link_libraries(mpic_ctl PRIVATE mpic::model mpic::host_shapes)
target_link_options(mpic_ctl PRIVATE LINKER:--no-undefined)
target_include_directories(mpic_ctl PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
mpic_target_warnings(mpic_ctl)
