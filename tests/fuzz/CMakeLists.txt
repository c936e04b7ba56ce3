# libFuzzer targets of every parser the Cortex-M image has (docs/link.md, "Fuzzing"), built by
# the fuzz preset with clang and -fsanitize=fuzzer,address,undefined (UBSan's findings abort):
#   mpic_fuzz_frame     link::FrameDecoder (COBS, CRC-32, resynchronisation), byte by byte
#   mpic_fuzz_packet    link::decode_lcm_packet (LCM's small-message datagram)
#   mpic_fuzz_messages  lcm-gen's C decoders of the image's messages, then what the image does
#                       with them: wire -> Q (loop::to_raw_sample) and a tick; configure() and
#                       a tick under the configuration; the operator's request
#   mpic_fuzz_binary64  fx::from_binary64 / to_binary64 against an exact reference
# and their seed corpus, generated at build time by make_corpus.py into corpus/<name>/ (the
# project's own messages, datagrams and frames of the paper's scenarios; edges of binary64).
enable_language(C)
include("${PROJECT_SOURCE_DIR}/cmake/MpicLcmC.cmake")
mpic_lcm_c_library(mpic_fuzz_lcmtypes_c)

set(_fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)
set(MPIC_FUZZERS frame packet messages binary64)
foreach(f IN LISTS MPIC_FUZZERS)
  add_executable(mpic_fuzz_${f} fuzz_${f}.cpp)
  target_link_libraries(mpic_fuzz_${f} PRIVATE mpic::model)
  target_compile_options(mpic_fuzz_${f} PRIVATE ${_fuzz_flags} -g)
  target_link_options(mpic_fuzz_${f} PRIVATE ${_fuzz_flags})
  mpic_target_warnings(mpic_fuzz_${f})
endforeach()
target_link_libraries(mpic_fuzz_messages PRIVATE mpic_fuzz_lcmtypes_c)
target_compile_options(mpic_fuzz_lcmtypes_c PRIVATE -fsanitize=fuzzer-no-link,address,undefined)

mpic_venv_python(_python)
set(_corpus "${CMAKE_CURRENT_BINARY_DIR}/corpus")
add_custom_command(
  OUTPUT "${_corpus}/stamp"
  COMMAND ${CMAKE_COMMAND} -E env "PYTHONPATH=${PROJECT_SOURCE_DIR}/tools"
          "${_python}" "${CMAKE_CURRENT_SOURCE_DIR}/make_corpus.py" "${_corpus}"
  DEPENDS make_corpus.py "${PROJECT_SOURCE_DIR}/tools/mpic_ref/scenarios.py"
          "${PROJECT_SOURCE_DIR}/tools/mpic_ref/hil.py"
  COMMENT "fuzz: the seed corpus"
  VERBATIM)
add_custom_target(mpic_fuzz_corpus ALL DEPENDS "${_corpus}/stamp")

# The manifest through which ./tools/mpic test finds the fuzzers and their corpora.
set(_entries "")
foreach(f IN LISTS MPIC_FUZZERS)
  string(APPEND _entries "    {\"name\": \"${f}\", \"binary\": \"$<TARGET_FILE:mpic_fuzz_${f}>\", \"corpus\": \"${_corpus}/${f}\"},\n")
endforeach()
string(REGEX REPLACE ",\n$" "\n" _entries "${_entries}")
file(GENERATE OUTPUT "${CMAKE_BINARY_DIR}/mpic_fuzz.json" CONTENT "{\n  \"fuzzers\": [\n${_entries}  ]\n}\n")
