# The benchmark kernels (mpic/bench/kernel.hpp): one list of named kernels with fixed inputs,
# compiled for the host and for the target, so that their outputs can be compared bit for bit.
#   mpic_bench_kernels   OBJECT library, kernels.cpp alone (its objects are what the target's
#                        soft-float check roots its call graph at)
#   mpic_bench_report    the line protocol (report.cpp)
#   mpic_kernel_bench_host   host executable printing the `out` lines (host builds only);
#                        the target image is firmware/board/<board>/
add_library(mpic_bench_kernels OBJECT kernels.cpp)
target_include_directories(mpic_bench_kernels PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(mpic_bench_kernels PUBLIC mpic::model)
mpic_target_warnings(mpic_bench_kernels)

add_library(mpic_bench_report STATIC report.cpp)
target_include_directories(mpic_bench_report PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
mpic_target_warnings(mpic_bench_report)

if(NOT CMAKE_CROSSCOMPILING)
  add_executable(mpic_kernel_bench_host host_main.cpp)
  target_link_libraries(mpic_kernel_bench_host PRIVATE mpic_bench_report mpic_bench_kernels)
  mpic_target_warnings(mpic_kernel_bench_host)
endif()
