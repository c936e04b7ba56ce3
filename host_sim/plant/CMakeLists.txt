# The plant simulator: host-only C++17 (heap, exceptions and Eigen are fine
# here: this is not firmware). mpic_plant_lib holds PlantNode (on a caller's lcm::LCM, for the
# one-process memq:// run too); mpic_plant is its process.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)  # Debian nlohmann-json3-dev (./tools/mpic setup)

add_library(mpic_plant_lib STATIC planar_arm.cpp run_spec.cpp plant_sim.cpp plant_node.cpp)
target_include_directories(mpic_plant_lib PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(mpic_plant_lib PUBLIC mpic_lcmtypes_cpp Eigen3::Eigen nlohmann_json::nlohmann_json)
target_compile_features(mpic_plant_lib PUBLIC cxx_std_17)
mpic_target_warnings(mpic_plant_lib)

add_executable(mpic_plant main.cpp)
target_link_libraries(mpic_plant PRIVATE mpic_plant_lib mpic::host_cli mpic::host_rt)
mpic_target_warnings(mpic_plant)
