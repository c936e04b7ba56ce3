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
gtest_discover_tests(test_planar_kinematics DISCOVERY_MODE PRE_TEST)
