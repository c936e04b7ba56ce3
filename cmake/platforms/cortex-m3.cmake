# Cortex-M3 (ARMv7-M: no DSP extension, no FPU; SMULL/SMLAL exist but take 3..7 cycles).
# Multilib: thumb/v7-m/nofp. Included by cmake/toolchains/arm-none-eabi.cmake.
set(MPIC_CPU cortex-m3)
set(MPIC_CPU_FLAGS "-mcpu=cortex-m3 -mthumb")
