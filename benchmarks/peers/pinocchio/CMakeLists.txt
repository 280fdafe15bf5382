# Side-by-side FK / Jacobian benchmark: motionrecon and Pinocchio in one binary.
# Built by benchmarks/run_fk_benchmarks.py (make bench) against the pip
# package `pin` (its cmeel prefix) and an install of motionrecon; not part of
# the default build.
cmake_minimum_required(VERSION 3.18)
project(bench_fk_peers LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(motionrecon REQUIRED)
find_package(pinocchio REQUIRED)
find_package(benchmark REQUIRED)
add_executable(bench_fk_vs_pinocchio bench_fk_vs_pinocchio.cc)
target_link_libraries(bench_fk_vs_pinocchio PRIVATE motionrecon::core pinocchio::pinocchio benchmark::benchmark)
target_compile_definitions(bench_fk_vs_pinocchio PRIVATE MOTIONRECON_DATA_DIR="${MOTIONRECON_DATA_DIR}")
