# The control core: header-only (include/mpic/: fixed, linalg, model, control, loop), templated
# on the scalar type, no heap, fixed sizes.
add_library(mpic_model INTERFACE)
add_library(mpic::model ALIAS mpic_model)
target_include_directories(mpic_model INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_compile_features(mpic_model INTERFACE cxx_std_17)

# The scalar of the step images (firmware/bench/, the board's images and manifest): a cross
# build for a core with an FPU (cmake/platforms/*.cmake sets MPIC_FPU: the cortex-m4f preset)
# measures the float step, the peer of the fixed-point step on the FPU-less core.
if(MPIC_FPU)
  set(MPIC_STEP_SCALAR float)
else()
  set(MPIC_STEP_SCALAR fixed)
endif()

# The benchmark kernels (host and target) and, in cross builds, the board port with its image.
add_subdirectory(bench)
if(CMAKE_CROSSCOMPILING)
  set(MPIC_BOARD mps2 CACHE STRING "Board port of cross builds: firmware/board/<MPIC_BOARD>")
  add_subdirectory(board/${MPIC_BOARD})
endif()
# The control loop's fixed-point tick compiled for the target and checked integer-only.
if(CMAKE_CROSSCOMPILING)
  add_subdirectory(loop)
  # The processor-in-the-loop application images (the loop on the board, LCM over UART0).
  add_subdirectory(app)
endif()
