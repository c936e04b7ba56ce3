# Board port: ARM MPS2 with the AN385 (Cortex-M3) or AN386 (Cortex-M4) FPGA image, as QEMU
# models it (qemu-system-arm -M mps2-an385 / mps2-an386). Cross builds only (cortex-m* presets).
#   mpic_board_mps2    OBJECT library: vector table and start-up, semihosting, SysTick and
#                      instruction counting; link it with mpic_board_mps2_link_options()
#   mpic_kernel_bench  the benchmark image (kernel_bench.cpp): mpic_kernel_bench.elf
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

set(MPIC_MPS2_LINKER_SCRIPT "${CMAKE_CURRENT_SOURCE_DIR}/mps2.ld")

add_library(mpic_board_mps2 OBJECT startup.cpp semihosting.cpp systick.cpp)
target_include_directories(mpic_board_mps2 PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
mpic_target_warnings(mpic_board_mps2)

# Link options of an MPS2 image: our start-up instead of crt0 (-nostartfiles), our memory map,
# and a map file next to the ELF.
function(mpic_board_mps2_link_options target)
  target_link_options(${target} PRIVATE -nostartfiles "-T${MPIC_MPS2_LINKER_SCRIPT}"
                      "LINKER:-Map=$<TARGET_FILE:${target}>.map")
  set_property(TARGET ${target} APPEND PROPERTY LINK_DEPENDS "${MPIC_MPS2_LINKER_SCRIPT}")
  set_target_properties(${target} PROPERTIES SUFFIX ".elf")
endfunction()

add_executable(mpic_kernel_bench kernel_bench.cpp)
target_link_libraries(mpic_kernel_bench PRIVATE mpic_board_mps2 mpic_bench_kernels
                      mpic_bench_report)
target_compile_definitions(mpic_kernel_bench PRIVATE "MPIC_TARGET_CPU=\"${MPIC_CPU}\"")
mpic_target_warnings(mpic_kernel_bench)
mpic_board_mps2_link_options(mpic_kernel_bench)

# The manifest (generated at generate time, in the build tree).
file(GENERATE OUTPUT "${CMAKE_BINARY_DIR}/mpic_target.json" CONTENT "{
  \"cpu\": \"${MPIC_CPU}\",
  \"board\": \"mps2\",
  \"qemu_machine\": \"${MPIC_QEMU_MACHINE}\",
  \"qemu_cpu\": \"${MPIC_CPU}\",
  \"elf\": \"$<TARGET_FILE:mpic_kernel_bench>\",
  \"kernel_objects\": [\"$<JOIN:$<TARGET_OBJECTS:mpic_bench_kernels>,\", \">\"],
  \"nm\": \"${CMAKE_NM}\",
  \"objdump\": \"${CMAKE_OBJDUMP}\",
  \"size\": \"${CMAKE_SIZE}\"
}
")
