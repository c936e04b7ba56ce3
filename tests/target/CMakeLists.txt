# Tests of the cross-built images, run by the HOST build's CTest: each cortex-m* preset's images
# under qemu-system-arm (tools/qemu_run.py) against the host build of the same code (the kernel
# image against mpic_kernel_bench_host, the control-step image against mpic_step_bench_host).
# The cross presets are built first by ./tools/mpic build/test; each cross build writes
# build/<preset>/mpic_target.json (firmware/board/mps2/CMakeLists.txt), the manifest these tests
# read. A missing manifest is a failure that says what to build.
#
# The kernel image (mpic_kernel_bench.elf, docs/target.md):
#   target.<preset>.bit_exact       `out` lines of QEMU == those of the host build
#   target.<preset>.deterministic   two QEMU runs print the same; counts equal across input sets
#   target.<preset>.symbols         no heap / exception / guard symbols in the ELF; no soft-float
#                                   helper or FP instruction reachable from the kernels
#   target.<preset>.calibration     125 ticks for 5 x 1000 instructions; M nops count M
# The control-step image (mpic_step_bench.elf, docs/target_step.md):
#   target.<preset>.step.bit_exact      torques, status, ranks and samples == the host build's
#   target.<preset>.step.deterministic  two runs print the same; one step()'s count is the same
#                                       for every probe state of a scenario
#   target.<preset>.step.symbols        as symbols, rooted at the controllers' step()
#                                       (configure() may use soft double)
#   target.<preset>.step.budget         the six-joint second-approach scenarios within the
#                                       bar of 42,000 instructions per step (4 kHz at 168 MHz),
#                                       and the per-law bars that are met within theirs
set(MPIC_TARGET_PRESETS cortex-m4 cortex-m3 CACHE STRING
    "Cross presets whose images the host tests run under QEMU")
# The float peer (docs/target_step.md, "The float peer"): presets whose step image is the float
# step on a core with an FPU; only that image is built (CMakePresets.json's build preset), and
# its counts depend on the data (branches of the float code), so it has no deterministic or
# budget test:
#   target.<preset>.step.bit_exact  == the host's float twin, mpic_step_float_bench_host
#   target.<preset>.step.symbols    no soft-float helper or double-precision instruction
set(MPIC_TARGET_FLOAT_PRESETS cortex-m4f CACHE STRING
    "Cross presets of the float step (FPU) whose step image the host tests run under QEMU")
set(MPIC_TARGET_BUILD_ROOT "${PROJECT_SOURCE_DIR}/build" CACHE PATH
    "Where the cross presets' build trees are (CMakePresets.json: build/<preset>)")
# Seconds one QEMU run may take (it takes well under one).
set(MPIC_QEMU_TIMEOUT_S 30)
set(MPIC_TARGET_TEST_TIMEOUT_S 120)

set(MPIC_TARGET_CHECKS "${CMAKE_CURRENT_SOURCE_DIR}/target_checks.py")

# target.<preset>.step.<check> for each of the CHECKS, against the host twin host_bench.
function(mpic_step_image_tests preset host_bench)
  set(manifest "${MPIC_TARGET_BUILD_ROOT}/${preset}/mpic_target.json")
  foreach(check IN LISTS ARGN)
    set(name "target.${preset}.step.${check}")
    add_test(NAME ${name}
             COMMAND "${Python3_EXECUTABLE}" "${MPIC_TARGET_CHECKS}" ${check}
                     --manifest "${manifest}" --preset ${preset} --image step
                     --host-bench "$<TARGET_FILE:${host_bench}>"
                     --timeout ${MPIC_QEMU_TIMEOUT_S})
    set_tests_properties(${name} PROPERTIES TIMEOUT ${MPIC_TARGET_TEST_TIMEOUT_S}
                                            LABELS "target;step")
  endforeach()
endfunction()

foreach(preset IN LISTS MPIC_TARGET_PRESETS)
  set(manifest "${MPIC_TARGET_BUILD_ROOT}/${preset}/mpic_target.json")
  foreach(check IN ITEMS bit_exact deterministic symbols calibration)
    set(name "target.${preset}.${check}")
    add_test(NAME ${name}
             COMMAND "${Python3_EXECUTABLE}" "${MPIC_TARGET_CHECKS}" ${check}
                     --manifest "${manifest}" --preset ${preset}
                     --host-bench "$<TARGET_FILE:mpic_kernel_bench_host>"
                     --timeout ${MPIC_QEMU_TIMEOUT_S})
    set_tests_properties(${name} PROPERTIES TIMEOUT ${MPIC_TARGET_TEST_TIMEOUT_S}
                                            LABELS target)
  endforeach()
  mpic_step_image_tests(${preset} mpic_step_bench_host bit_exact deterministic symbols budget)
endforeach()
foreach(preset IN LISTS MPIC_TARGET_FLOAT_PRESETS)
  mpic_step_image_tests(${preset} mpic_step_float_bench_host bit_exact symbols)
endforeach()
