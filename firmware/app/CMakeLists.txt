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

# The messages' code is lcm-gen's C output, generated at build time (cmake/MpicLcmC.cmake). Its
# string decoder allocates; the image decodes no string (it only encodes config_ack_t's), and
# the link has no heap (a malloc would not link).
enable_language(C)
include("${PROJECT_SOURCE_DIR}/cmake/MpicLcmC.cmake")
mpic_lcm_c_library(mpic_lcmtypes_c)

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
