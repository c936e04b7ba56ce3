# The project's Python: the interpreter ./tools/mpic passes (Python3_EXECUTABLE, the venv's),
# else <source>/.venv/bin/python (the same venv).
#   mpic_venv_python(<var>)  sets <var> in the caller's scope
function(mpic_venv_python var)
  if(Python3_EXECUTABLE)
    set(${var} "${Python3_EXECUTABLE}" PARENT_SCOPE)
  else()
    set(${var} "${PROJECT_SOURCE_DIR}/.venv/bin/python" PARENT_SCOPE)
  endif()
endfunction()
