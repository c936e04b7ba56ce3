# Cortex-M4F: the Cortex-M4 with its single-precision FPU (FPv4-SP, 16 double registers) and
# the hard-float ABI. The float build of the control step runs here as the peer of the
# fixed-point step on an FPU-less M4 (docs/target_step.md, "The float peer"); the start-up
# enables CP10/CP11 in CPACR (firmware/board/mps2/startup.cpp).
# -ffp-contract=off: no a * b + c fused into VFMA. Fusion rounds once instead of twice, so the
# same source would give other bits than the host's float build (x86-64 SSE, no FMA), and the
# error-free transformations of mpic/model/compensated.hpp need their products rounded.
# std::fma stays a fused VFMA.F32, as its definition asks.
# -fno-math-errno: std::sqrt is VSQRT.F32 alone, without the test of its result and the call
# of newlib's sqrtf that would set errno for a negative argument (the firmware reads no errno;
# the result, NaN, is the same bits either way).
# Multilib: thumb/v7e-m+fp/hard. Included by cmake/toolchains/arm-none-eabi.cmake.
set(MPIC_CPU cortex-m4)
set(MPIC_FPU fpv4-sp-d16)
set(MPIC_CPU_FLAGS
    "-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -ffp-contract=off -fno-math-errno")
