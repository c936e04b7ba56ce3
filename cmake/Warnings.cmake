# Strict warnings for the project's own targets (never for third-party code).
#   mpic_target_warnings(<target>)
# MPIC_WARNINGS_AS_ERRORS (default ON) adds -Werror.
set(MPIC_WARNING_FLAGS
    -Wall
    -Wextra
    -Wpedantic
    -Wshadow
    -Wconversion
    -Wsign-conversion
    -Wdouble-promotion
)

function(mpic_target_warnings target)
  get_target_property(target_type ${target} TYPE)
  if(target_type STREQUAL "INTERFACE_LIBRARY")
    message(FATAL_ERROR "mpic_target_warnings: ${target} is an interface library; "
                        "apply the warnings to the targets that compile its headers")
  endif()
  target_compile_options(${target} PRIVATE ${MPIC_WARNING_FLAGS})
  if(MPIC_WARNINGS_AS_ERRORS)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
