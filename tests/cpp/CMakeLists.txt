find_package(GTest REQUIRED)
include(GoogleTest)

foreach(name rotation skeleton motion bvh forward_kinematics camera cost_functions pose_solver multilevel_bspline displacement_map damped_least_squares envelope_cholesky point_targets clip_solver parallel_for robust_residual dof_map)
  add_executable(${name}_test ${name}_test.cc)
  target_link_libraries(${name}_test PRIVATE motionrecon::core GTest::gtest_main)
  target_compile_definitions(${name}_test PRIVATE
    MOTIONRECON_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
    MOTIONRECON_FIXTURE_DIR="${PROJECT_SOURCE_DIR}/tests/fixtures"
    MOTIONRECON_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}")
  gtest_discover_tests(${name}_test DISCOVERY_TIMEOUT 60)
endforeach()
# The solver's Levenberg-Marquardt, the thread pool, the robust residual, the Ceres cost
# functions and the B-spline lattices are private: their tests read the source tree.
foreach(name damped_least_squares envelope_cholesky parallel_for robust_residual cost_functions pose_solver clip_solver
        multilevel_bspline)
  target_include_directories(${name}_test PRIVATE ${PROJECT_SOURCE_DIR}/cpp/src)
endforeach()

# A C++ application builds against the installed package (find_package).
add_test(NAME install_and_build_example
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DEXAMPLE_DIR=${PROJECT_SOURCE_DIR}/examples/fk_demo
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_example
    -DDATA_FILE=${PROJECT_SOURCE_DIR}/data/mocap/cmu_10_04_walk.bvh
    -DGENERATOR=${CMAKE_GENERATOR}
    -P ${PROJECT_SOURCE_DIR}/tests/cmake/install_example.cmake)
