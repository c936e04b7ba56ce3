# MPIC_SANITIZE=ON: AddressSanitizer + UndefinedBehaviorSanitizer for every target of the
# build (host builds only), with UB reports fatal so that CTest sees them as failures.
if(MPIC_SANITIZE)
  if(CMAKE_CROSSCOMPILING)
    message(FATAL_ERROR "MPIC_SANITIZE is for host builds only")
  endif()
  set(MPIC_SANITIZER_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=all
                           -fno-omit-frame-pointer)
  add_compile_options(${MPIC_SANITIZER_FLAGS})
  add_link_options(${MPIC_SANITIZER_FLAGS})
endif()
