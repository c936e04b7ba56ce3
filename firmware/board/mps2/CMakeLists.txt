# Board port: ARM MPS2 with the AN385 (Cortex-M3) or AN386 (Cortex-M4, with its FPU for the
# cortex-m4f platform) FPGA image, as QEMU models it (qemu-system-arm -M mps2-an385 /
# mps2-an386: QEMU's Cortex-M4 carries the FPv4-SP unit). Cross builds only (cortex-m* presets).
#   mpic_board_mps2    OBJECT library: vector table and start-up, semihosting, SysTick, TIMER0,
#                      UART0 and instruction counting; link it with mpic_board_mps2_link_options()
#   mpic_board_mps2_standalone  the same without semihosting (MPIC_BOARD_SEMIHOSTING=0), for
#                      an image that runs on a board without a debugger: text output is dropped,
#                      exit and faults stop the core (semihosting.hpp)
#   mpic_board_mps2_bench  OBJECT library: what the benchmark images share (bench_image.cpp:
#                      calibration, the count/stack loop, the closing lines)
#   mpic_kernel_bench  the benchmark image (kernel_bench.cpp): mpic_kernel_bench.elf
#   mpic_step_bench    the control-step image (step_bench.cpp): mpic_step_bench.elf; its
#                      controller's scalar is MPIC_STEP_SCALAR (firmware/CMakeLists.txt)
#   mpic_step_profile  one step per scenario between markers (step_profile.cpp), for
#                      tools/step_profile.py
#   mpic_shape_bench   the control-step image of the shape cases (step_bench.cpp against
#                      the shape cases: every N, NV and law), built on demand
#                      (EXCLUDE_FROM_ALL; `./tools/mpic target count --shapes`)
# and ${CMAKE_BINARY_DIR}/mpic_target.json, the manifest through which the host build's tests
# (tests/target/) and `./tools/mpic target` find the image, the tools and the QEMU machine.

# QEMU machine and CPU of each supported core (docs/target.md).
set(MPIC_MPS2_MACHINE_cortex-m4 mps2-an386)
set(MPIC_MPS2_MACHINE_cortex-m3 mps2-an385)
if(NOT DEFINED MPIC_MPS2_MACHINE_${MPIC_CPU})
  message(FATAL_ERROR "board mps2: no FPGA image for CPU '${MPIC_CPU}' "
                      "(supported: cortex-m4 -> AN386, cortex-m3 -> AN385)")
endif()
set(MPIC_QEMU_MACHINE ${MPIC_MPS2_MACHINE_${MPIC_CPU}})
set(MPIC_QEMU_MACHINE ${MPIC_QEMU_MACHINE} PARENT_SCOPE)  # for the PIL images (firmware/app/)

set(MPIC_MPS2_LINKER_SCRIPT "${CMAKE_CURRENT_SOURCE_DIR}/mps2.ld")
# Also for the images linked elsewhere with mpic_board_mps2_link_options() (firmware/app/).
set(MPIC_MPS2_LINKER_SCRIPT "${MPIC_MPS2_LINKER_SCRIPT}" PARENT_SCOPE)

foreach(_variant IN ITEMS mpic_board_mps2 mpic_board_mps2_standalone)
  add_library(${_variant} OBJECT startup.cpp semihosting.cpp systick.cpp timer.cpp uart.cpp)
  target_include_directories(${_variant} PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
  mpic_target_warnings(${_variant})
endforeach()
target_compile_definitions(mpic_board_mps2 PUBLIC MPIC_BOARD_SEMIHOSTING=1)
target_compile_definitions(mpic_board_mps2_standalone PUBLIC MPIC_BOARD_SEMIHOSTING=0)

# Link options of an MPS2 image: our start-up instead of crt0 (-nostartfiles), our memory map,
# and a map file next to the ELF.
function(mpic_board_mps2_link_options target)
  target_link_options(${target} PRIVATE -nostartfiles "-T${MPIC_MPS2_LINKER_SCRIPT}"
                      "LINKER:-Map=$<TARGET_FILE:${target}>.map")
  set_property(TARGET ${target} APPEND PROPERTY LINK_DEPENDS "${MPIC_MPS2_LINKER_SCRIPT}")
  set_target_properties(${target} PROPERTIES SUFFIX ".elf")
endfunction()

add_library(mpic_board_mps2_bench OBJECT bench_image.cpp)
target_link_libraries(mpic_board_mps2_bench PUBLIC mpic_board_mps2 mpic_bench_report)
mpic_target_warnings(mpic_board_mps2_bench)

add_executable(mpic_kernel_bench kernel_bench.cpp)
target_link_libraries(mpic_kernel_bench PRIVATE mpic_board_mps2 mpic_board_mps2_bench
                      mpic_bench_kernels mpic_bench_report)
target_compile_definitions(mpic_kernel_bench PRIVATE "MPIC_TARGET_CPU=\"${MPIC_CPU}\"")
mpic_target_warnings(mpic_kernel_bench)
mpic_board_mps2_link_options(mpic_kernel_bench)

# The control step (firmware/bench/step_*.cpp, docs/target_step.md). configure() converts the
# double configuration (soft-double helpers, allowed there); the step must not reach them.
add_executable(mpic_step_bench step_bench.cpp)
target_link_libraries(mpic_step_bench PRIVATE mpic_board_mps2 mpic_board_mps2_bench
                      mpic_step_cases mpic_step_kernels mpic_bench_report)
target_compile_definitions(mpic_step_bench PRIVATE "MPIC_TARGET_CPU=\"${MPIC_CPU}\"")
mpic_target_warnings(mpic_step_bench)
mpic_board_mps2_link_options(mpic_step_bench)
# One step per scenario between two marker calls, for the instruction-trace profile of
# tools/step_profile.py (not run by the tests).
add_executable(mpic_step_profile step_profile.cpp)
target_link_libraries(mpic_step_profile PRIVATE mpic_board_mps2 mpic_board_mps2_bench
                      mpic_step_cases mpic_step_kernels mpic_bench_report)
target_compile_definitions(mpic_step_profile PRIVATE "MPIC_TARGET_CPU=\"${MPIC_CPU}\"")
mpic_target_warnings(mpic_step_profile)
mpic_board_mps2_link_options(mpic_step_profile)
add_executable(mpic_shape_bench EXCLUDE_FROM_ALL step_bench.cpp)
target_link_libraries(mpic_shape_bench PRIVATE mpic_board_mps2 mpic_board_mps2_bench
                      mpic_shape_cases mpic_shape_kernels mpic_bench_report)
target_compile_definitions(mpic_shape_bench PRIVATE "MPIC_TARGET_CPU=\"${MPIC_CPU}\"")
mpic_target_warnings(mpic_shape_bench)
mpic_board_mps2_link_options(mpic_shape_bench)

# The manifest (generated at generate time, in the build tree).
file(GENERATE OUTPUT "${CMAKE_BINARY_DIR}/mpic_target.json" CONTENT "{
  \"cpu\": \"${MPIC_CPU}\",
  \"board\": \"mps2\",
  \"qemu_machine\": \"${MPIC_QEMU_MACHINE}\",
  \"qemu_cpu\": \"${MPIC_CPU}\",
  \"platform\": \"${MPIC_PLATFORM}\",
  \"fpu\": \"${MPIC_FPU}\",
  \"step_scalar\": \"${MPIC_STEP_SCALAR}\",
  \"elf\": \"$<TARGET_FILE:mpic_kernel_bench>\",
  \"kernel_objects\": [\"$<JOIN:$<TARGET_OBJECTS:mpic_bench_kernels>,\", \">\"],
  \"step_elf\": \"$<TARGET_FILE:mpic_step_bench>\",
  \"step_objects\": [\"$<JOIN:$<TARGET_OBJECTS:mpic_step_kernels>,\", \">\"],
  \"step_profile_elf\": \"$<TARGET_FILE:mpic_step_profile>\",
  \"shape_elf\": \"$<TARGET_FILE:mpic_shape_bench>\",
  \"nm\": \"${CMAKE_NM}\",
  \"objdump\": \"${CMAKE_OBJDUMP}\",
  \"addr2line\": \"${CMAKE_ADDR2LINE}\",
  \"size\": \"${CMAKE_SIZE}\"
}
")
