# The controller's C ABI (mpic_ctl.h) as a shared library for the host tools: probe, accuracy
# and the firmware engine of ./tools/mpic sim (tools/mpic_ref/firmware.py loads it).
#   mpic_ctl.cpp            the C functions; mpic_ctl_create's shape dispatch
#   ctl_SCALAR_nN.cpp       the controllers of one scalar and N joints, NV = 0..2 (ctl_impl.hpp):
#                           generated into the build tree from ctl_instances.cpp.in, one
#                           translation unit per (scalar, N) to compile in parallel
# --no-undefined: a shape that ctl_base.hpp lists but no translation unit instantiates fails
# the link instead of the library's load.
set(mpic_ctl_instances "")
foreach(MPIC_CTL_SCALAR IN ITEMS fixed float double)
  string(SUBSTRING "${MPIC_CTL_SCALAR}" 0 1 first)
  string(SUBSTRING "${MPIC_CTL_SCALAR}" 1 -1 rest)
  string(TOUPPER "${first}" first)
  set(MPIC_CTL_KIND "k${first}${rest}")  # host::ScalarKind::kFixed, kFloat, kDouble
  foreach(MPIC_CTL_JOINTS RANGE 2 6)
    set(unit "${CMAKE_CURRENT_BINARY_DIR}/ctl_${MPIC_CTL_SCALAR}_n${MPIC_CTL_JOINTS}.cpp")
    configure_file(ctl_instances.cpp.in "${unit}" @ONLY)
    list(APPEND mpic_ctl_instances "${unit}")
  endforeach()
endforeach()
add_library(mpic_ctl SHARED mpic_ctl.cpp ${mpic_ctl_instances})
target_link_libraries(mpic_ctl PRIVATE mpic::model mpic::host_shapes)
target_link_options(mpic_ctl PRIVATE LINKER:--no-undefined)
target_include_directories(mpic_ctl PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
mpic_target_warnings(mpic_ctl)
