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
set(MPIC_GOLDEN_KINEMATICS_CSV "${MPIC_GOLDEN_DIR}/kinematics.csv")
add_custom_command(
  OUTPUT "${MPIC_GOLDEN_KINEMATICS_CSV}"
  COMMAND ${CMAKE_COMMAND} -E env "PYTHONPATH=${PROJECT_SOURCE_DIR}/tools"
          "${Python3_EXECUTABLE}" "${PROJECT_SOURCE_DIR}/tools/gen_golden_kinematics.py"
          --out "${MPIC_GOLDEN_KINEMATICS_CSV}"
  DEPENDS "${PROJECT_SOURCE_DIR}/tools/gen_golden_kinematics.py"
          "${PROJECT_SOURCE_DIR}/tools/mpic_ref/arm.py"
  COMMENT "Generating golden kinematics vectors from the float64 reference"
  VERBATIM)
add_custom_target(golden_kinematics DEPENDS "${MPIC_GOLDEN_KINEMATICS_CSV}")

add_executable(test_planar_kinematics test_planar_kinematics.cpp)
target_link_libraries(test_planar_kinematics PRIVATE mpic::model GTest::gtest_main)
target_compile_definitions(test_planar_kinematics PRIVATE
  "MPIC_GOLDEN_KINEMATICS_CSV=\"${MPIC_GOLDEN_KINEMATICS_CSV}\"")
mpic_target_warnings(test_planar_kinematics)
add_dependencies(test_planar_kinematics golden_kinematics)
gtest_discover_tests(test_planar_kinematics TEST_PREFIX "kinematics." DISCOVERY_MODE PRE_TEST)

# Arm dynamics M(q), h(q, qd) (mpic/model/planar_dynamics.hpp) in the double, float and
# fixed-point builds, against golden vectors of the float64 reference generated at build time;
# planar_model_no_float.cpp compiles the fixed-point model with float and double poisoned.
set(MPIC_GOLDEN_DYNAMICS_CSV "${MPIC_GOLDEN_DIR}/dynamics.csv")
add_custom_command(
  OUTPUT "${MPIC_GOLDEN_DYNAMICS_CSV}"
  COMMAND ${CMAKE_COMMAND} -E env "PYTHONPATH=${PROJECT_SOURCE_DIR}/tools"
          "${Python3_EXECUTABLE}" "${PROJECT_SOURCE_DIR}/tools/gen_golden_dynamics.py"
          --out "${MPIC_GOLDEN_DYNAMICS_CSV}"
  DEPENDS "${PROJECT_SOURCE_DIR}/tools/gen_golden_dynamics.py"
          "${PROJECT_SOURCE_DIR}/tools/mpic_ref/arm.py"
  COMMENT "Generating golden dynamics vectors from the float64 reference"
  VERBATIM)
add_custom_target(golden_dynamics DEPENDS "${MPIC_GOLDEN_DYNAMICS_CSV}")

add_executable(test_planar_dynamics test_planar_dynamics.cpp planar_model_no_float.cpp)
target_link_libraries(test_planar_dynamics PRIVATE mpic::model GTest::gtest_main)
target_compile_definitions(test_planar_dynamics PRIVATE
  "MPIC_GOLDEN_DYNAMICS_CSV=\"${MPIC_GOLDEN_DYNAMICS_CSV}\"")
mpic_target_warnings(test_planar_dynamics)
add_dependencies(test_planar_dynamics golden_dynamics)
gtest_discover_tests(test_planar_dynamics TEST_PREFIX "dynamics." DISCOVERY_MODE PRE_TEST)

# Polar task coordinates (mpic/model/polar_task.hpp) in the three builds, against golden
# vectors of the float64 reference (tasks.polar_map) generated at build time.
set(MPIC_GOLDEN_POLAR_CSV "${MPIC_GOLDEN_DIR}/polar.csv")
add_custom_command(
  OUTPUT "${MPIC_GOLDEN_POLAR_CSV}"
  COMMAND ${CMAKE_COMMAND} -E env "PYTHONPATH=${PROJECT_SOURCE_DIR}/tools"
          "${Python3_EXECUTABLE}" "${PROJECT_SOURCE_DIR}/tools/gen_golden_polar.py"
          --out "${MPIC_GOLDEN_POLAR_CSV}"
  DEPENDS "${PROJECT_SOURCE_DIR}/tools/gen_golden_polar.py"
          "${PROJECT_SOURCE_DIR}/tools/gen_golden_kinematics.py"
          "${PROJECT_SOURCE_DIR}/tools/mpic_ref/arm.py"
          "${PROJECT_SOURCE_DIR}/tools/mpic_ref/tasks.py"
  COMMENT "Generating golden polar task vectors from the float64 reference"
  VERBATIM)
add_custom_target(golden_polar DEPENDS "${MPIC_GOLDEN_POLAR_CSV}")

add_executable(test_polar_task test_polar_task.cpp)
target_link_libraries(test_polar_task PRIVATE mpic::model GTest::gtest_main)
target_compile_definitions(test_polar_task PRIVATE
  "MPIC_GOLDEN_POLAR_CSV=\"${MPIC_GOLDEN_POLAR_CSV}\"")
mpic_target_warnings(test_polar_task)
add_dependencies(test_polar_task golden_polar)
gtest_discover_tests(test_polar_task TEST_PREFIX "kinematics.polar." DISCOVERY_MODE PRE_TEST)

# Integer kernels of the fixed-point core (mpic/fixed/intmath.hpp). The references are
# long double libm and __int128 in the test itself, so there is no golden file.
add_executable(test_intmath test_intmath.cpp intmath_no_float.cpp)
target_link_libraries(test_intmath PRIVATE mpic::model GTest::gtest_main)
mpic_target_warnings(test_intmath)
gtest_discover_tests(test_intmath TEST_PREFIX "intmath." DISCOVERY_MODE PRE_TEST)
# The header's constants and polynomial coefficients must be what the script derives.
add_test(NAME intmath_coeffs_match
         COMMAND "${Python3_EXECUTABLE}" "${PROJECT_SOURCE_DIR}/tools/gen_intmath_coeffs.py"
                 --check "${PROJECT_SOURCE_DIR}/firmware/include/mpic/fixed/intmath.hpp")

# The Q-format scalar (mpic/fixed/fixed.hpp): rounding, saturation, flag, formats, accumulator,
# against exact __int128 / long double references in the test itself.
add_executable(test_fixed test_fixed.cpp)
target_link_libraries(test_fixed PRIVATE mpic::model GTest::gtest_main)
mpic_target_warnings(test_fixed)
gtest_discover_tests(test_fixed TEST_PREFIX "fixed." DISCOVERY_MODE PRE_TEST)

# Linear-algebra kernels (mpic/linalg/) in the float, double and fixed-point builds, against
# golden vectors of the float64 reference generated into the build tree at build time.
set(MPIC_GOLDEN_LINALG_TXT "${MPIC_GOLDEN_DIR}/linalg.txt")
add_custom_command(
  OUTPUT "${MPIC_GOLDEN_LINALG_TXT}"
  COMMAND ${CMAKE_COMMAND} -E env "PYTHONPATH=${PROJECT_SOURCE_DIR}/tools"
          "${Python3_EXECUTABLE}" "${PROJECT_SOURCE_DIR}/tools/gen_golden_linalg.py"
          --out "${MPIC_GOLDEN_LINALG_TXT}"
  DEPENDS "${PROJECT_SOURCE_DIR}/tools/gen_golden_linalg.py"
          "${PROJECT_SOURCE_DIR}/tools/mpic_ref/arm.py"
          "${PROJECT_SOURCE_DIR}/tools/mpic_ref/scenarios.py"
  COMMENT "Generating golden linear-algebra vectors from the float64 reference"
  VERBATIM)
add_custom_target(golden_linalg DEPENDS "${MPIC_GOLDEN_LINALG_TXT}")

add_executable(test_linalg test_linalg.cpp)
target_link_libraries(test_linalg PRIVATE mpic::model GTest::gtest_main)
target_compile_definitions(test_linalg PRIVATE
  "MPIC_GOLDEN_LINALG_TXT=\"${MPIC_GOLDEN_LINALG_TXT}\"")
mpic_target_warnings(test_linalg)
add_dependencies(test_linalg golden_linalg)
gtest_discover_tests(test_linalg TEST_PREFIX "linalg." DISCOVERY_MODE PRE_TEST)
