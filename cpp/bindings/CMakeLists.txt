find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
pybind11_add_module(_core
  module.cc
  numpy_util.cc
  bind_rotation.cc
  bind_skeleton.cc
  bind_motion.cc
  bind_bvh.cc
  bind_forward_kinematics.cc
  bind_pose_solver.cc
  bind_clip_solver.cc
  bind_multilevel_bspline.cc)
target_link_libraries(_core PRIVATE motionrecon::core)
target_compile_options(_core PRIVATE -Wall -Wextra)
install(TARGETS _core DESTINATION motionrecon)

# The clips the demo and the examples use ship inside the package (motionrecon/data),
# with their keytime side-cars and the licence note, without a second copy in the tree.
install(FILES
  ${PROJECT_SOURCE_DIR}/data/mocap/cmu_10_01_soccer_kick.bvh
  ${PROJECT_SOURCE_DIR}/data/mocap/cmu_10_01_soccer_kick.keytimes.json
  ${PROJECT_SOURCE_DIR}/data/mocap/cmu_10_02_soccer_kick.bvh
  ${PROJECT_SOURCE_DIR}/data/mocap/cmu_10_02_soccer_kick.keytimes.json
  ${PROJECT_SOURCE_DIR}/data/mocap/SOURCES.md
  DESTINATION motionrecon/data)
install(FILES ${PROJECT_SOURCE_DIR}/data/joint_maps/cmu.json DESTINATION motionrecon/data/joint_maps)
install(FILES
  ${PROJECT_SOURCE_DIR}/data/profiles/cmu.json
  ${PROJECT_SOURCE_DIR}/data/profiles/mixamo.json
  ${PROJECT_SOURCE_DIR}/data/profiles/bandai_namco.json
  ${PROJECT_SOURCE_DIR}/data/profiles/lafan1.json
  DESTINATION motionrecon/data/profiles)
