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
  bind_multilevel_bspline.cc)
target_link_libraries(_core PRIVATE motionrecon::core)
target_compile_options(_core PRIVATE -Wall -Wextra)
install(TARGETS _core DESTINATION motionrecon)
