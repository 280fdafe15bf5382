# A minimal C++ application using the installed motionrecon core.
cmake_minimum_required(VERSION 3.18)
project(fk_demo LANGUAGES CXX)
find_package(motionrecon 0.1 REQUIRED)
add_executable(fk_demo main.cc)
target_link_libraries(fk_demo PRIVATE motionrecon::core)
