# Cortex-M4 (ARMv7E-M: DSP instructions SMLAL, SMMUL, SSAT, ...). The controller is built WITHOUT
# the FPU: -mfloat-abi=soft, so no FP register or instruction is ever used (the FPU need not be
# enabled and the context switch stays integer-only); the fixed-point core needs no float anyway.
# Multilib: thumb/v7e-m/nofp. Included by cmake/toolchains/arm-none-eabi.cmake.
set(MPIC_CPU cortex-m4)
set(MPIC_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfloat-abi=soft")
