find_package(benchmark REQUIRED)
add_executable(bench_forward_kinematics bench_forward_kinematics.cc)
target_link_libraries(bench_forward_kinematics PRIVATE motionrecon::core benchmark::benchmark)
target_compile_definitions(bench_forward_kinematics PRIVATE MOTIONRECON_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
