# Cross toolchain: GNU Arm Embedded (Debian's gcc-arm-none-eabi + newlib), bare metal.
#
# Used through the cortex-m* presets of CMakePresets.json, which also set MPIC_PLATFORM (the CPU:
# its flags live in cmake/platforms/<MPIC_PLATFORM>.cmake) and MPIC_BOARD (firmware/board/<name>).
# By hand:
#   cmake -S . -B build/cortex-m4 -G Ninja \
#     -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/arm-none-eabi.cmake -DMPIC_PLATFORM=cortex-m4
#
# What every bare-metal translation unit gets, whatever the CPU:
#   -ffunction-sections -fdata-sections   one section per function/object, so that the linker's
#                                         --gc-sections drops everything unreferenced
#   -fno-exceptions -fno-rtti             no unwinder, no type_info, no __cxa_throw, no personality
#   -fno-threadsafe-statics               no __cxa_guard_* around function-local statics
#                                         (single core, no RTOS; the image has no such statics)
# No -specs: not nano.specs (we use no stdio, and its size-optimised memcpy/memset are byte
# loops), not nosys.specs or rdimon.specs (both provide _sbrk, i.e. a heap). newlib's libc.a
# is linked for memcpy/memset only; malloc in it needs _sbrk, which nothing defines, so any heap
# use fails to link. Startup files come from the board (-nostartfiles, firmware/board/).
set(CMAKE_SYSTEM_NAME Generic)     # bare metal: no OS, CMAKE_CROSSCOMPILING is TRUE
set(CMAKE_SYSTEM_PROCESSOR arm)

set(MPIC_TOOLCHAIN_PREFIX arm-none-eabi-)
find_program(MPIC_CROSS_CXX ${MPIC_TOOLCHAIN_PREFIX}g++ REQUIRED)
find_program(MPIC_CROSS_CC ${MPIC_TOOLCHAIN_PREFIX}gcc REQUIRED)
set(CMAKE_C_COMPILER "${MPIC_CROSS_CC}")
set(CMAKE_CXX_COMPILER "${MPIC_CROSS_CXX}")
set(CMAKE_ASM_COMPILER "${MPIC_CROSS_CC}")
find_program(CMAKE_OBJCOPY ${MPIC_TOOLCHAIN_PREFIX}objcopy REQUIRED)
find_program(CMAKE_OBJDUMP ${MPIC_TOOLCHAIN_PREFIX}objdump REQUIRED)
find_program(CMAKE_NM ${MPIC_TOOLCHAIN_PREFIX}nm REQUIRED)
find_program(CMAKE_SIZE ${MPIC_TOOLCHAIN_PREFIX}size REQUIRED)

# No OS to link executables against in CMake's compiler checks: test-compile static libraries.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

# Search the target's sysroot for libraries, headers and packages (so host packages such as
# GoogleTest are never picked up), and the host for programs (the cross tools, python, qemu).
execute_process(COMMAND "${CMAKE_CXX_COMPILER}" -print-sysroot
                OUTPUT_VARIABLE MPIC_CROSS_SYSROOT OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT MPIC_CROSS_SYSROOT)
  set(MPIC_CROSS_SYSROOT /usr/lib/arm-none-eabi)  # Debian's layout; -print-sysroot is empty
endif()
set(CMAKE_FIND_ROOT_PATH "${MPIC_CROSS_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# The CPU: flags per core in cmake/platforms/. The toolchain file is read again in each
# try-compile project, which sees MPIC_PLATFORM only through this list.
set(MPIC_PLATFORM "" CACHE STRING "Target CPU: a file cmake/platforms/<MPIC_PLATFORM>.cmake")
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES MPIC_PLATFORM)
set(MPIC_PLATFORM_FILE "${CMAKE_CURRENT_LIST_DIR}/../platforms/${MPIC_PLATFORM}.cmake")
if(NOT MPIC_PLATFORM OR NOT EXISTS "${MPIC_PLATFORM_FILE}")
  file(GLOB MPIC_KNOWN_PLATFORMS RELATIVE "${CMAKE_CURRENT_LIST_DIR}/../platforms"
       "${CMAKE_CURRENT_LIST_DIR}/../platforms/*.cmake")
  message(FATAL_ERROR "MPIC_PLATFORM='${MPIC_PLATFORM}': set it to one of "
                      "${MPIC_KNOWN_PLATFORMS} (without .cmake), or use a cortex-m* preset")
endif()
include("${MPIC_PLATFORM_FILE}")  # sets MPIC_CPU_FLAGS

set(MPIC_BAREMETAL_FLAGS "-ffunction-sections -fdata-sections")
set(MPIC_BAREMETAL_CXX_FLAGS "-fno-exceptions -fno-rtti -fno-threadsafe-statics")
set(CMAKE_C_FLAGS_INIT "${MPIC_CPU_FLAGS} ${MPIC_BAREMETAL_FLAGS}")
set(CMAKE_CXX_FLAGS_INIT "${MPIC_CPU_FLAGS} ${MPIC_BAREMETAL_FLAGS} ${MPIC_BAREMETAL_CXX_FLAGS}")
set(CMAKE_ASM_FLAGS_INIT "${MPIC_CPU_FLAGS}")
# The compile flags are on the link line too (multilib selection: thumb/v7e-m/nofp etc.).
set(CMAKE_EXE_LINKER_FLAGS_INIT "-Wl,--gc-sections")
