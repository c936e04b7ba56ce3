# The control core: header-only, templated on the scalar type, no heap, fixed sizes.
# Later issues add the fixed-point math, the controllers and the control loop here.
add_library(mpic_model INTERFACE)
add_library(mpic::model ALIAS mpic_model)
target_include_directories(mpic_model INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_compile_features(mpic_model INTERFACE cxx_std_17)
