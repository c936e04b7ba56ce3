# lcm-gen's C output of the project's LCM types (lcm-gen -c --c-no-pubsub: no LCM library, only
# its header-only core types lcm_coretypes.h), generated into the build tree at build time with
# the venv's lcm-gen (never committed). Used by the Cortex-M images (firmware/app/) and by the
# fuzzers of the messages' decoders (tests/fuzz/).
#   mpic_lcm_c_library(<target>)  a static library of the generated C, its headers SYSTEM.
include("${CMAKE_CURRENT_LIST_DIR}/VenvPython.cmake")

function(mpic_lcm_c_library target)
  mpic_venv_python(_python)
  execute_process(
    COMMAND "${_python}" -c
            "import lcm, os; print(os.path.dirname(os.path.dirname(os.path.abspath(lcm.__file__))))"
    OUTPUT_VARIABLE _lcm_prefix RESULT_VARIABLE _rc OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(NOT _rc EQUAL 0 OR NOT EXISTS "${_lcm_prefix}/bin/lcm-gen")
    message(FATAL_ERROR "${target}: lcm-gen not found through ${_python} (run ./tools/mpic setup)")
  endif()
  file(GLOB _lcm_files CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/lcmtypes/*.lcm")
  list(SORT _lcm_files)
  set(_gen "${CMAKE_CURRENT_BINARY_DIR}/lcm_c")
  set(_c_out "")
  foreach(f IN LISTS _lcm_files)
    get_filename_component(t "${f}" NAME_WE)
    list(APPEND _c_out "${_gen}/mpic_${t}.c" "${_gen}/mpic_${t}.h")
  endforeach()
  add_custom_command(
    OUTPUT ${_c_out}
    COMMAND ${CMAKE_COMMAND} -E rm -rf "${_gen}"
    COMMAND ${CMAKE_COMMAND} -E make_directory "${_gen}"
    COMMAND "${_lcm_prefix}/bin/lcm-gen" -c --c-no-pubsub --c-cpath "${_gen}" --c-hpath "${_gen}" ${_lcm_files}
    DEPENDS ${_lcm_files}
    COMMENT "lcm-gen: C of the mpic LCM types"
    VERBATIM)
  set(_c_sources ${_c_out})
  list(FILTER _c_sources INCLUDE REGEX "\\.c$")
  add_library(${target} STATIC ${_c_sources})
  # SYSTEM: the generated code and LCM's core types are not held to the project's warnings.
  target_include_directories(${target} SYSTEM PUBLIC "${_gen}" "${_lcm_prefix}/include")
endfunction()
