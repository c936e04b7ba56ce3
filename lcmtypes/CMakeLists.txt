# lcm-gen of lcmtypes/*.lcm into the build tree at build time (rule 5: never committed).
#
# LCM itself is the pinned PyPI wheel `lcm` (tools/requirements.txt) in the project's venv: its
# site-packages holds liblcm, the headers, lcm-gen, lcm.jar and the CMake package config.
#
# Outputs (under ${CMAKE_CURRENT_BINARY_DIR} = <build>/lcmtypes):
#   cpp/mpic/<type>.hpp      C++ (target mpic_lcmtypes_cpp: #include "mpic/joint_state_t.hpp")
#   python/mpic/<type>.py    Python package `mpic` (PYTHONPATH=<build>/lcmtypes/python)
#   mpic_lcmtypes.jar        Java classes, for lcm-spy's CLASSPATH (if a JDK is found)
#   mpic_lcmtypes.json       the paths above plus lcm.jar / lcm-spy, for the tools (written at
#                            configure time; the files it names exist after the build)

# --- the venv's LCM
include(VenvPython)
mpic_venv_python(_mpic_lcm_python)
set(_mpic_lcm_hint "run ./tools/mpic setup (it installs lcm from tools/requirements.txt into .venv)")
if(NOT EXISTS "${_mpic_lcm_python}")
  message(FATAL_ERROR "LCM: the venv's Python ${_mpic_lcm_python} does not exist; ${_mpic_lcm_hint}")
endif()
# The wheel's prefix is the site-packages directory that holds the `lcm` module.
execute_process(
  COMMAND "${_mpic_lcm_python}" -c
          "import lcm, os; print(os.path.dirname(os.path.dirname(os.path.abspath(lcm.__file__))))"
  OUTPUT_VARIABLE MPIC_LCM_PREFIX
  ERROR_VARIABLE _mpic_lcm_err
  RESULT_VARIABLE _mpic_lcm_rc
  OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT _mpic_lcm_rc EQUAL 0)
  message(FATAL_ERROR "LCM: `import lcm` failed in ${_mpic_lcm_python}:\n${_mpic_lcm_err}\n"
                      "${_mpic_lcm_hint}")
endif()
set(MPIC_LCM_CMAKE_DIR "${MPIC_LCM_PREFIX}/lib/lcm/cmake")
if(NOT EXISTS "${MPIC_LCM_CMAKE_DIR}/lcmConfig.cmake")
  message(FATAL_ERROR "LCM: no CMake package config at ${MPIC_LCM_CMAKE_DIR}/lcmConfig.cmake "
                      "(the lcm wheel is not the pinned one?); ${_mpic_lcm_hint}")
endif()
find_package(lcm CONFIG REQUIRED PATHS "${MPIC_LCM_CMAKE_DIR}" NO_DEFAULT_PATH)
if(NOT lcm_VERSION VERSION_EQUAL 1.5.3)
  message(WARNING "LCM ${lcm_VERSION} found, the project pins 1.5.3 (tools/requirements.txt)")
endif()
set(MPIC_LCM_JAR "${MPIC_LCM_PREFIX}/share/java/lcm.jar")
set(MPIC_LCM_BIN_DIR "${MPIC_LCM_PREFIX}/bin")
message(STATUS "LCM ${lcm_VERSION}: ${MPIC_LCM_PREFIX}")

# --- the types: one struct per file, named as the file
file(GLOB MPIC_LCM_FILES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.lcm")
list(SORT MPIC_LCM_FILES)
set(MPIC_LCM_PACKAGE mpic)
set(_gen "${CMAKE_CURRENT_BINARY_DIR}")
set(_cpp_out "")
set(_py_out "${_gen}/python/${MPIC_LCM_PACKAGE}/__init__.py")
set(_java_out "")
foreach(f IN LISTS MPIC_LCM_FILES)
  get_filename_component(t "${f}" NAME_WE)
  list(APPEND _cpp_out "${_gen}/cpp/${MPIC_LCM_PACKAGE}/${t}.hpp")
  list(APPEND _py_out "${_gen}/python/${MPIC_LCM_PACKAGE}/${t}.py")
  list(APPEND _java_out "${_gen}/java/${MPIC_LCM_PACKAGE}/${t}.java")
endforeach()

# C++ and Python. The Python package's __init__.py is appended to by lcm-gen, so the package
# directory is made afresh each time.
add_custom_command(
  OUTPUT ${_cpp_out} ${_py_out}
  COMMAND ${CMAKE_COMMAND} -E rm -rf "${_gen}/cpp" "${_gen}/python"
  COMMAND "$<TARGET_FILE:lcm-gen>" --cpp --cpp-hpath "${_gen}/cpp" ${MPIC_LCM_FILES}
  COMMAND "$<TARGET_FILE:lcm-gen>" --python --ppath "${_gen}/python" ${MPIC_LCM_FILES}
  DEPENDS ${MPIC_LCM_FILES} "$<TARGET_FILE:lcm-gen>"
  COMMENT "lcm-gen: C++ and Python of the mpic LCM types"
  VERBATIM)
add_custom_target(mpic_lcmtypes_gen ALL DEPENDS ${_cpp_out} ${_py_out})

# mpic_lcmtypes_cpp: #include "mpic/joint_state_t.hpp" and liblcm. SYSTEM: the generated code
# is not held to the project's warnings.
add_library(mpic_lcmtypes_cpp INTERFACE)
target_include_directories(mpic_lcmtypes_cpp SYSTEM INTERFACE "${_gen}/cpp")
target_link_libraries(mpic_lcmtypes_cpp INTERFACE lcm)
add_dependencies(mpic_lcmtypes_cpp mpic_lcmtypes_gen)
# LCM's core types (lcm_coretypes.h) move doubles through int64_t pointers
# (__double_decode_array casts double* to int64_t*), which breaks C++'s strict-aliasing rule:
# GCC 12 at -O2 then decodes every double of a message as 0 where the decode is inlined next to
# its reads (a decoded torque_command_t read 0 N m while the bytes held 1.44 N m). Every user
# of the generated types compiles without that assumption.
target_compile_options(mpic_lcmtypes_cpp INTERFACE -fno-strict-aliasing)
add_library(mpic::lcmtypes_cpp ALIAS mpic_lcmtypes_cpp)

set(MPIC_LCMTYPES_PYTHON_DIR "${_gen}/python" CACHE INTERNAL "PYTHONPATH entry of the mpic LCM types")

# Java: javac against lcm.jar, one jar for lcm-spy (it finds the types on its CLASSPATH).
set(MPIC_LCMTYPES_JAR "")
find_package(Java 1.8 COMPONENTS Development)
if(Java_FOUND AND EXISTS "${MPIC_LCM_JAR}")
  set(MPIC_LCMTYPES_JAR "${_gen}/mpic_lcmtypes.jar")
  add_custom_command(
    OUTPUT "${MPIC_LCMTYPES_JAR}"
    COMMAND ${CMAKE_COMMAND} -E rm -rf "${_gen}/java" "${_gen}/java_classes"
    COMMAND "$<TARGET_FILE:lcm-gen>" --java --jpath "${_gen}/java" ${MPIC_LCM_FILES}
    COMMAND ${CMAKE_COMMAND} -E make_directory "${_gen}/java_classes"
    COMMAND "${Java_JAVAC_EXECUTABLE}" -nowarn -encoding UTF-8
            -cp "${MPIC_LCM_JAR}" -d "${_gen}/java_classes" ${_java_out}
    COMMAND "${Java_JAR_EXECUTABLE}" cf "${MPIC_LCMTYPES_JAR}" -C "${_gen}/java_classes" .
    BYPRODUCTS ${_java_out}
    DEPENDS ${MPIC_LCM_FILES} "$<TARGET_FILE:lcm-gen>"
    COMMENT "lcm-gen + javac: ${MPIC_LCMTYPES_JAR} (lcm-spy's CLASSPATH)"
    VERBATIM)
  add_custom_target(mpic_lcmtypes_java ALL DEPENDS "${MPIC_LCMTYPES_JAR}")
  message(STATUS "LCM types: Java jar for lcm-spy with ${Java_JAVAC_EXECUTABLE}")
elseif(NOT Java_FOUND)
  message(STATUS "LCM types: no JDK found (javac), so no mpic_lcmtypes.jar: lcm-spy will not "
                 "decode the mpic channels. Install openjdk-17-jdk-headless (./tools/mpic setup).")
else()
  message(STATUS "LCM types: ${MPIC_LCM_JAR} missing, so no mpic_lcmtypes.jar; ${_mpic_lcm_hint}")
endif()

# Where the tools (the launcher, lcm-spy's command) find all this.
file(CONFIGURE OUTPUT "${_gen}/mpic_lcmtypes.json" CONTENT [[{
  "lcm_version": "@lcm_VERSION@",
  "lcm_prefix": "@MPIC_LCM_PREFIX@",
  "lcm_bin_dir": "@MPIC_LCM_BIN_DIR@",
  "lcm_jar": "@MPIC_LCM_JAR@",
  "python_path": "@MPIC_LCMTYPES_PYTHON_DIR@",
  "cpp_include": "@_gen@/cpp",
  "types_jar": "@MPIC_LCMTYPES_JAR@"
}
]] @ONLY)
