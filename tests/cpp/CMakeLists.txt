# Host unit tests of the firmware core (GoogleTest from Debian's libgtest-dev, run by CTest).
find_package(GTest REQUIRED)
include(GoogleTest)

# Golden vectors come from the float64 reference (tools/mpic_ref) through the venv's Python;
# they are generated into the build tree at build time and never committed.
if(NOT Python3_EXECUTABLE)
  message(FATAL_ERROR
    "Python3_EXECUTABLE is not set: the golden vectors need the project's venv.\n"
    "Configure with ./tools/mpic build (it runs setup and passes it), or add\n"
    "  -DPython3_EXECUTABLE=${PROJECT_SOURCE_DIR}/.venv/bin/python")
endif()
if(NOT EXISTS "${Python3_EXECUTABLE}")
  message(FATAL_ERROR "Python3_EXECUTABLE=${Python3_EXECUTABLE} does not exist; "
                      "run ./tools/mpic setup")
endif()

set(MPIC_GOLDEN_DIR "${CMAKE_BINARY_DIR}/golden")

# mpic_host_test(<name> PREFIX <ctest prefix> SOURCES <files...>
#                [GOLDEN <file name> DEFINE <macro> GENERATOR <script> DEPENDS <inputs...>])
# A GoogleTest executable <name> with the project warnings, its tests registered as
# <prefix><Suite>.<Test>. With GOLDEN, <script> (tools/) writes ${MPIC_GOLDEN_DIR}/<file name>
# at build time with the venv's Python (regenerated when the script or DEPENDS change), and
# the test gets its path as the string macro <macro>.
function(mpic_host_test name)
  cmake_parse_arguments(ARG "" "PREFIX;GOLDEN;DEFINE;GENERATOR" "SOURCES;DEPENDS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE mpic::model GTest::gtest_main)
  mpic_target_warnings(${name})
  # The test executables at -O1 in the Release build (after the preset's -O3, so it wins): at
  # -O3 the optimiser on the tests' own templates is most of the host build's time
  # (test_linalg.cpp in a fresh two-core build: 162 s at -O3, 65 s at -O1). The firmware's -O3
  # code is what the C ABI library, the nodes and the step bench's host twins run, and the
  # sanitizer preset runs these tests at -O0.
  target_compile_options(${name} PRIVATE $<$<CONFIG:Release>:-O1>)
  if(ARG_GOLDEN)
    set(out "${MPIC_GOLDEN_DIR}/${ARG_GOLDEN}")
    set(script "${PROJECT_SOURCE_DIR}/tools/${ARG_GENERATOR}")
    add_custom_command(
      OUTPUT "${out}"
      COMMAND ${CMAKE_COMMAND} -E env "PYTHONPATH=${PROJECT_SOURCE_DIR}/tools"
              "${Python3_EXECUTABLE}" "${script}" --out "${out}"
      DEPENDS "${script}" ${ARG_DEPENDS}
      COMMENT "Generating golden vectors ${ARG_GOLDEN} from the float64 reference"
      VERBATIM)
    # The executable's link step waits for the golden file (LINK_DEPENDS), its compiles do not
    # (add_dependencies would hold every object of the target until the file is generated).
    add_custom_target(golden_${name} DEPENDS "${out}")
    set_property(TARGET ${name} APPEND PROPERTY LINK_DEPENDS "${out}")
    target_compile_definitions(${name} PRIVATE "${ARG_DEFINE}=\"${out}\"")
  endif()
  gtest_discover_tests(${name} TEST_PREFIX "${ARG_PREFIX}" DISCOVERY_MODE PRE_TEST)
endfunction()

set(MPIC_REF "${PROJECT_SOURCE_DIR}/tools/mpic_ref")
set(MPIC_GOLDEN_CSV_TOOL "${PROJECT_SOURCE_DIR}/tools/golden_csv.py")

# Planar kinematics (mpic/model/planar_kinematics.hpp) in float, double and fixed point.
mpic_host_test(test_planar_kinematics PREFIX "kinematics." SOURCES test_planar_kinematics.cpp
  GOLDEN kinematics.csv DEFINE MPIC_GOLDEN_KINEMATICS_CSV GENERATOR gen_golden_kinematics.py
  DEPENDS "${MPIC_GOLDEN_CSV_TOOL}" "${MPIC_REF}/arm.py")

# Arm dynamics M(q), h(q, qd) (mpic/model/planar_dynamics.hpp) in the double, float and
# fixed-point builds; planar_model_no_float.cpp compiles the fixed-point model with float and
# double poisoned.
mpic_host_test(test_planar_dynamics PREFIX "dynamics."
  SOURCES test_planar_dynamics.cpp planar_model_no_float.cpp
  GOLDEN dynamics.csv DEFINE MPIC_GOLDEN_DYNAMICS_CSV GENERATOR gen_golden_dynamics.py
  DEPENDS "${MPIC_GOLDEN_CSV_TOOL}" "${MPIC_REF}/arm.py")

# Polar task coordinates (mpic/model/polar_task.hpp) against tasks.polar_map.
mpic_host_test(test_polar_task PREFIX "kinematics.polar." SOURCES test_polar_task.cpp
  GOLDEN polar.csv DEFINE MPIC_GOLDEN_POLAR_CSV GENERATOR gen_golden_polar.py
  DEPENDS "${MPIC_GOLDEN_CSV_TOOL}" "${PROJECT_SOURCE_DIR}/tools/gen_golden_kinematics.py"
          "${MPIC_REF}/arm.py" "${MPIC_REF}/tasks.py")

# Integer kernels of the fixed-point core (mpic/fixed/intmath.hpp). The references are
# long double libm and __int128 in the test itself, so there is no golden file.
mpic_host_test(test_intmath PREFIX "intmath." SOURCES test_intmath.cpp intmath_no_float.cpp)
# The header's constants and polynomial coefficients must be what the script derives.
add_test(NAME intmath_coeffs_match
         COMMAND "${Python3_EXECUTABLE}" "${PROJECT_SOURCE_DIR}/tools/gen_intmath_coeffs.py"
                 --check "${PROJECT_SOURCE_DIR}/firmware/include/mpic/fixed/intmath_tables.hpp")

# The Q-format scalar (mpic/fixed/fixed.hpp): rounding, saturation, flag, formats, accumulator,
# against exact __int128 / long double references in the test itself.
mpic_host_test(test_fixed PREFIX "fixed." SOURCES test_fixed.cpp)

# binary64 <-> Q by integer operations (mpic/fixed/binary64.hpp), against the host's
# floating-point conversion bit for bit: every edge and random doubles.
mpic_host_test(test_binary64 PREFIX "fixed." SOURCES test_binary64.cpp)

# Heap-free text (mpic/text/format.hpp): printf's %.6g of a double against glibc's, edges and
# random doubles; the envelope violation's text (mpic/control/envelope_text.hpp).
mpic_host_test(test_text PREFIX "text." SOURCES test_text.cpp)

# Linear-algebra kernels (mpic/linalg/) in the float, double and fixed-point builds.
mpic_host_test(test_linalg PREFIX "linalg." SOURCES test_linalg.cpp test_linalg_properties.cpp
  GOLDEN linalg.txt DEFINE MPIC_GOLDEN_LINALG_TXT GENERATOR gen_golden_linalg.py
  DEPENDS "${MPIC_REF}/arm.py" "${MPIC_REF}/scenarios.py")

# The controller (mpic/control/): configuration, limits, flags, and 100,000 closed-loop steps
# with the heap interposed.
mpic_host_test(test_controller PREFIX "controller." SOURCES test_controller.cpp)

# The control loop (mpic/loop/): bad samples rejected and counted, timeout into safe mode,
# re-arm, rejected configurations, deadlines on a simulated clock, the polar wrench
# conversion, zero heap in the tick.
mpic_host_test(test_control_loop PREFIX "loop." SOURCES test_control_loop.cpp)

# The firmware host process's LCM adapter (host_sim/firmware_node/) on memq:// in one process:
# decode failures, configuration acks, commands, telemetry (compute times on a fake clock),
# lockstep timeout and re-arm, the shapes built, the command line.
if(TARGET mpic_firmware_node_lib)
  mpic_host_test(test_firmware_node PREFIX "hil.node." SOURCES test_firmware_node.cpp)
  target_link_libraries(test_firmware_node PRIVATE mpic_firmware_node_lib)
endif()

# The serial link's layers (mpic/link/): CRC-32, COBS, frames, and LCM's small-message
# datagram against lcm-cpp over udpm:// in a private network namespace the test makes.
if(TARGET mpic_lcmtypes_cpp)
  mpic_host_test(test_link PREFIX "link." SOURCES test_link.cpp)
  target_link_libraries(test_link PRIVATE mpic::lcmtypes_cpp)
endif()

# The serial bridge (host_sim/serial_bridge/) on a pty pair, the test playing the board.
if(TARGET mpic_serial_bridge_lib)
  mpic_host_test(test_serial_bridge PREFIX "hil.bridge." SOURCES test_serial_bridge.cpp)
  target_link_libraries(test_serial_bridge PRIVATE mpic_serial_bridge_lib)
endif()

# The plant simulator (host_sim/plant/): PlantNode's handshake and lockstep loop on memq:// with a
# fake firmware node in the same process (round-trip latencies on a fake clock), the LCM log,
# sensor models, force profiles.
if(TARGET mpic_plant_lib)
  mpic_host_test(test_plant_node PREFIX "hil.plant." SOURCES test_plant_node.cpp)
  target_link_libraries(test_plant_node PRIVATE mpic_plant_lib)
endif()

# The host programs' shared code (host/): the command-line parser of mpic_plant,
# mpic_firmware_node and mpic_hil, and the shape dispatch of the C ABI and the firmware node.
if(TARGET mpic_host_cli)
  mpic_host_test(test_host_common PREFIX "host." SOURCES test_host_common.cpp)
  target_link_libraries(test_host_common PRIVATE mpic::host_cli mpic::host_shapes)
endif()

# The controller's C ABI (host/ctl_abi/, not in sanitizer builds): mpic_ctl_create makes the
# requested shape of every scalar and nothing else.
if(TARGET mpic_ctl)
  mpic_host_test(test_ctl_abi PREFIX "host.abi." SOURCES test_ctl_abi.cpp)
  target_link_libraries(test_ctl_abi PRIVATE mpic_ctl)
endif()

# Compensated arithmetic and the floating-point builds' task deviation
# (mpic/model/compensated.hpp, mpic/control/precise_deviation.hpp) against long double.
mpic_host_test(test_compensated PREFIX "compensated." SOURCES test_compensated.cpp)
# The float build's own trigonometry (mpic/model/float_trig.hpp) against long double.
mpic_host_test(test_float_trig PREFIX "float_trig." SOURCES test_float_trig.cpp)
