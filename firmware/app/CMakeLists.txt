# The processor-in-the-loop application images (docs/link.md, "The image"): the control loop
# with its controller in static storage, speaking the project's LCM messages over UART0 in the
# serial link's frames. Cross builds only. One image per shape (N, NV):
#   mpic_pil_n<N>_v<NV>.elf   for QEMU (semihosting: the mode word and the timing lines)
#   mpic_board_n<N>_v<NV>.elf standalone, for a board (no semihosting, real time from reset)
# and ${CMAKE_BINARY_DIR}/mpic_pil.json, the manifest through which the host tools find them.
#
# The stack: 8 KiB. Its measured high-water mark over the paper's scenarios, configuration
# included, is 5.8 KB (docs/link.md); the image reports it with its timing.
set(MPIC_PIL_STACK_BYTES 8192)

# The messages' code is lcm-gen's C output (lcm-gen -c --c-no-pubsub: no LCM library, only
# its header-only core types lcm_coretypes.h), generated here at build time from lcmtypes/ with
# the venv's lcm-gen (rule 5). Its string decoder allocates; the image decodes no string (it
# only encodes config_ack_t's), and the link has no heap (a malloc would not link).
enable_language(C)

if(Python3_EXECUTABLE)
  set(_python "${Python3_EXECUTABLE}")
else()
  set(_python "${PROJECT_SOURCE_DIR}/.venv/bin/python")
endif()
execute_process(
  COMMAND "${_python}" -c
          "import lcm, os; print(os.path.dirname(os.path.dirname(os.path.abspath(lcm.__file__))))"
  OUTPUT_VARIABLE _lcm_prefix RESULT_VARIABLE _rc OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT _rc EQUAL 0 OR NOT EXISTS "${_lcm_prefix}/bin/lcm-gen")
  message(FATAL_ERROR "PIL images: lcm-gen not found through ${_python} (run ./tools/mpic setup)")
endif()
set(_lcm_gen "${_lcm_prefix}/bin/lcm-gen")
set(_lcm_include "${_lcm_prefix}/include")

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
  COMMAND "${_lcm_gen}" -c --c-no-pubsub --c-cpath "${_gen}" --c-hpath "${_gen}" ${_lcm_files}
  DEPENDS ${_lcm_files}
  COMMENT "lcm-gen: C of the mpic LCM types for the target"
  VERBATIM)
set(_c_sources ${_c_out})
list(FILTER _c_sources INCLUDE REGEX "\\.c$")
add_library(mpic_lcmtypes_c STATIC ${_c_sources})
# SYSTEM: the generated code and LCM's core types are not held to the project's warnings.
target_include_directories(mpic_lcmtypes_c SYSTEM PUBLIC "${_gen}" "${_lcm_include}")

# One image: the shape (n, nv), the board library (with or without semihosting) and the mode
# it starts in without a semihosting command line (0 lockstep, 1 real time); its manifest entry
# is appended to the list variable `entries`.
function(mpic_pil_image name n nv board realtime entries)
  add_executable(${name} pil_image.cpp)
  target_compile_definitions(${name} PRIVATE MPIC_PIL_JOINTS=${n} MPIC_PIL_VIRTUAL=${nv}
                                             MPIC_PIL_REALTIME=${realtime})
  target_link_libraries(${name} PRIVATE ${board} mpic_bench_report mpic_lcmtypes_c mpic::model)
  mpic_target_warnings(${name})
  mpic_board_mps2_link_options(${name})
  target_link_options(${name} PRIVATE "LINKER:--defsym=STACK_SIZE=${MPIC_PIL_STACK_BYTES}")
  set(_e "${${entries}}")
  string(APPEND _e "    {\"joints\": ${n}, \"virtual\": ${nv}, \"elf\": \"$<TARGET_FILE:${name}>\"},\n")
  set(${entries} "${_e}" PARENT_SCOPE)
endfunction()

# The emulator's images, every shape the host node has (N = 2..6 joints, NV = 0..2 virtual
# end-points): mpic_pil_n<N>_v<NV>.elf, semihosting on (the mode word, the timing lines).
set(_manifest_images "")
foreach(n RANGE 2 6)
  foreach(nv RANGE 0 2)
    mpic_pil_image(mpic_pil_n${n}_v${nv} ${n} ${nv} mpic_board_mps2 0 _manifest_images)
  endforeach()
endforeach()
# Standalone images for a board without a debugger (no semihosting; real time from reset):
# mpic_board_n<N>_v<NV>.elf for the shapes of MPIC_BOARD_SHAPES ("N:NV;..."; default the
# paper's 6-joint shape, a user adds theirs: -DMPIC_BOARD_SHAPES="6:1;4:0").
set(MPIC_BOARD_SHAPES "6:1" CACHE STRING "shapes N:NV of the standalone board images")
set(_manifest_board "")
foreach(shape IN LISTS MPIC_BOARD_SHAPES)
  string(REPLACE ":" ";" shape "${shape}")
  list(GET shape 0 n)
  list(GET shape 1 nv)
  mpic_pil_image(mpic_board_n${n}_v${nv} ${n} ${nv} mpic_board_mps2_standalone 1 _manifest_board)
endforeach()
foreach(v IN ITEMS _manifest_images _manifest_board)
  string(REGEX REPLACE ",\n$" "\n" ${v} "${${v}}")
endforeach()
file(GENERATE OUTPUT "${CMAKE_BINARY_DIR}/mpic_pil.json" CONTENT "{
  \"cpu\": \"${MPIC_CPU}\",
  \"qemu_machine\": \"${MPIC_QEMU_MACHINE}\",
  \"qemu_cpu\": \"${MPIC_CPU}\",
  \"images\": [
${_manifest_images}  ],
  \"board_images\": [
${_manifest_board}  ]
}
")
