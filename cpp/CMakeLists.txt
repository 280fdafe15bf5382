include(GNUInstallDirs)
add_library(motionrecon_core
  src/status.cc
  src/rotation.cc
  src/dof_map.cc
  src/skeleton.cc
  src/motion.cc
  src/bvh.cc
  src/bvh_hierarchy.cc
  src/bvh_write.cc
  src/forward_kinematics.cc
  src/camera.cc
  src/cost_functions.cc
  src/damped_least_squares.cc
  src/envelope_cholesky.cc
  src/point_targets.cc
  src/pose_solver.cc
  src/robust_residual.cc
  src/camera_fit.cc
  src/frame_problem.cc
  src/packed_function.cc
  src/initial_camera.cc
  src/focal_length_search.cc
  src/clip_costs.cc
  src/clip_solver.cc
  src/clip_lm.cc
  src/clip_lm_step.cc
  src/clip_lm_terms.cc
  src/parallel_for.cc
  src/multilevel_bspline.cc
  src/multilevel_bspline_evaluate.cc
  src/multilevel_bspline_lattice.cc
  src/displacement_map.cc
)
add_library(motionrecon::core ALIAS motionrecon_core)
set_target_properties(motionrecon_core PROPERTIES
  EXPORT_NAME core
  OUTPUT_NAME motionrecon
  POSITION_INDEPENDENT_CODE ON)
target_include_directories(motionrecon_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(motionrecon_core PUBLIC cxx_std_17)
# Every translation unit, ours and our users', must agree on GLM's options
# (docs/building.md): identity-initialised quaternions, gtx headers allowed.
target_compile_definitions(motionrecon_core PUBLIC GLM_FORCE_CTOR_INIT GLM_ENABLE_EXPERIMENTAL)
target_link_libraries(motionrecon_core PUBLIC glm::glm Ceres::ceres)
target_compile_options(motionrecon_core PRIVATE -Wall -Wextra -Wpedantic)
# `#pragma omp simd` only (vectorised reductions in a fixed order); no OpenMP runtime.
target_compile_options(motionrecon_core PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-fopenmp-simd>)

if(MOTIONRECON_INSTALL)
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  install(TARGETS motionrecon_core EXPORT motionreconTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
    INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(DIRECTORY include/motionrecon DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  set(_mr_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/motionrecon)
  install(EXPORT motionreconTargets NAMESPACE motionrecon:: DESTINATION ${_mr_cmake_dir})
  configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/motionreconConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/motionreconConfig.cmake INSTALL_DESTINATION ${_mr_cmake_dir})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/motionreconConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/motionreconConfig.cmake
    ${CMAKE_CURRENT_BINARY_DIR}/motionreconConfigVersion.cmake DESTINATION ${_mr_cmake_dir})
endif()
