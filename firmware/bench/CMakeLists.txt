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

# The controller's control step as benchmark kernels (mpic/bench/step.hpp, docs/target_step.md):
#   mpic_step_cases_header  tools/gen_step_cases.py writes the scenarios' configurations and
#                           probe states (from the float64 reference) into the build tree,
#                           ${CMAKE_BINARY_DIR}/generated/mpic/bench/step_cases.hpp, at build
#                           time with the venv's Python; never committed
#   mpic_step_kernels       OBJECT library, step_kernels.cpp alone: the static controllers and
#                           their step() (the target's soft-float check roots its call graph at
#                           its objects)
#   mpic_step_cases         OBJECT library: the step kernels' table (configure, probe states,
#                           outputs, checks)
#   mpic_step_bench_host    host executable printing the `out` lines (host builds only); the
#                           target image is firmware/board/<board>/ (mpic_step_bench)
# (the float step's set, for the float peer: mpic_step_float_bench_host and its objects)
# and the same for the shape cases (every N = 2..6, NV = 0..2 and law: gen_step_cases.py
# --shapes, into ${CMAKE_BINARY_DIR}/generated_shapes/), built only on demand
# (EXCLUDE_FROM_ALL: `./tools/mpic target count --shapes` builds mpic_shape_bench):
#   mpic_shape_cases_header, mpic_shape_kernels, mpic_shape_cases, mpic_shape_bench_host
if(NOT Python3_EXECUTABLE)
  message(FATAL_ERROR
    "Python3_EXECUTABLE is not set: the step benchmark's cases are generated with the project's "
    "venv.\nConfigure with ./tools/mpic build (it runs setup and passes it), or add\n"
    "  -DPython3_EXECUTABLE=${PROJECT_SOURCE_DIR}/.venv/bin/python")
endif()
set(MPIC_STEP_CASES_SCRIPT "${PROJECT_SOURCE_DIR}/tools/gen_step_cases.py")
set(mpic_ref "${PROJECT_SOURCE_DIR}/tools/mpic_ref")
set(MPIC_STEP_CASES_DEPENDS
    "${MPIC_STEP_CASES_SCRIPT}" "${mpic_ref}/__init__.py" "${mpic_ref}/arm.py"
    "${mpic_ref}/controller.py" "${mpic_ref}/ctl_config.py" "${mpic_ref}/firmware.py"
    "${mpic_ref}/laws.py" "${mpic_ref}/scenarios.py" "${mpic_ref}/sim.py" "${mpic_ref}/tasks.py")

# One set of step cases: the generated header ${include_dir}/mpic/bench/step_cases.hpp
# (gen_step_cases.py with the ARGS), the targets mpic_<name>_cases_header, the OBJECT
# libraries mpic_<name>_kernels and mpic_<name>_cases (step_kernels.cpp, step_cases.cpp
# against that header) and, on the host, mpic_<name>_bench_host. ON_DEMAND: not in the
# default build (EXCLUDE_FROM_ALL). SCALAR fixed (default) or float: the controller's scalar
# (step_slots.hpp, MPIC_STEP_FLOAT).
function(mpic_step_case_set name include_dir comment)
  cmake_parse_arguments(PARSE_ARGV 3 arg "ON_DEMAND" "SCALAR" "ARGS")
  if(NOT arg_SCALAR)
    set(arg_SCALAR fixed)
  endif()
  if(NOT arg_SCALAR MATCHES "^(fixed|float)$")
    message(FATAL_ERROR "mpic_step_case_set(${name}): SCALAR '${arg_SCALAR}' is not fixed or float")
  endif()
  set(header "${include_dir}/mpic/bench/step_cases.hpp")
  add_custom_command(
    OUTPUT "${header}"
    COMMAND ${CMAKE_COMMAND} -E env "PYTHONPATH=${PROJECT_SOURCE_DIR}/tools"
            "${Python3_EXECUTABLE}" "${MPIC_STEP_CASES_SCRIPT}" ${arg_ARGS} --out "${header}"
    DEPENDS ${MPIC_STEP_CASES_DEPENDS}
    COMMENT "${comment}"
    VERBATIM)
  add_custom_target(mpic_${name}_cases_header DEPENDS "${header}")
  set(exclude "")
  if(arg_ON_DEMAND)
    set(exclude EXCLUDE_FROM_ALL)
  endif()
  add_library(mpic_${name}_kernels OBJECT ${exclude} step_kernels.cpp "${header}")
  add_library(mpic_${name}_cases OBJECT ${exclude} step_cases.cpp "${header}")
  foreach(lib IN ITEMS mpic_${name}_kernels mpic_${name}_cases)
    target_include_directories(${lib} PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include" "${include_dir}")
    target_link_libraries(${lib} PUBLIC mpic::model)
    add_dependencies(${lib} mpic_${name}_cases_header)
    if(arg_SCALAR STREQUAL "float")
      target_compile_definitions(${lib} PUBLIC MPIC_STEP_FLOAT=1)
    endif()
    mpic_target_warnings(${lib})
  endforeach()
  if(NOT CMAKE_CROSSCOMPILING)
    add_executable(mpic_${name}_bench_host ${exclude} step_host_main.cpp)
    target_link_libraries(mpic_${name}_bench_host PRIVATE mpic_bench_report mpic_${name}_cases
                          mpic_${name}_kernels)
    mpic_target_warnings(mpic_${name}_bench_host)
  endif()
endfunction()

mpic_step_case_set(step "${CMAKE_BINARY_DIR}/generated"
                   "Generating the step benchmark's cases (step_cases.hpp) from the float64 reference"
                   SCALAR ${MPIC_STEP_SCALAR})
# The float peer's host twin (mpic_step_float_bench_host): the same cases with the float
# scalar, whose out lines the Cortex-M4F step image must equal bit for bit
# (tests/target/: target.cortex-m4f.step.bit_exact; `./tools/mpic target count`).
if(NOT CMAKE_CROSSCOMPILING)
  mpic_step_case_set(step_float "${CMAKE_BINARY_DIR}/generated_float"
                     "Generating the float step benchmark's cases (generated_float/.../step_cases.hpp)"
                     SCALAR float)
endif()
# The shape cases: the same sources against the other generated header (the float step's on a
# core with an FPU, as the step image).
mpic_step_case_set(shape "${CMAKE_BINARY_DIR}/generated_shapes"
                   "Generating the shape benchmark's cases (generated_shapes/.../step_cases.hpp)"
                   SCALAR ${MPIC_STEP_SCALAR} ARGS --shapes ON_DEMAND)
