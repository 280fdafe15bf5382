// Bindings of pose_solver.h (and the camera of camera.h).
#include <pybind11/native_enum.h>
#include <pybind11/stl.h>

#include <cmath>

#include "motionrecon/camera.h"
#include "motionrecon/pose_solver.h"
#include "numpy_util.h"

namespace motionrecon::bindings {
namespace {

const Names<RobustLoss> kLoss{
    "SolverOptions",
    {{"none", RobustLoss::kNone}, {"huber", RobustLoss::kHuber}, {"cauchy", RobustLoss::kCauchy}}};
const Names<SolveStrategy> kStrategy{"SolverOptions",
                                     {{"joint", SolveStrategy::kJoint},
                                      {"alternating", SolveStrategy::kAlternating},
                                      {"camera_only", SolveStrategy::kCameraOnly}}};
const Names<SolverBackend> kBackend{
    "SolverOptions", {{"lm", SolverBackend::kDenseLm}, {"ceres", SolverBackend::kCeresProblem}}};

const char* InitialCameraName(InitialCamera c) {
  switch (c) {
    case InitialCamera::kPelvisAndHips:
      return "pelvis_and_hips";
    case InitialCamera::kTorsoPoints:
      return "torso_points";
    case InitialCamera::kNeighbourFrame:
      return "neighbour_frame";
    case InitialCamera::kGiven:
      return "given";
    case InitialCamera::kPreviousFrame:
      return "previous_frame";
    default:
      return "none";
  }
}

}  // namespace

void BindPoseSolver(py::module_& m) {
  // The C++ flag bits themselves, as a Python enum.IntFlag (FrameSolution.flags holds them).
  py::native_enum<FrameFlag>(m, "FrameFlag", "enum.IntFlag",
                             "Status bits of a solved frame (FrameSolution.flags).")
      .value("CONVERGED", kConverged, "the last solve reported convergence")
      .value("TOO_FEW_FEATURES", kTooFewFeatures, "kept the reference pose and an interpolated camera")
      .value("CAMERA_FALLBACK", kCameraFallback, "initial camera not from the pelvis and both hips")
      .value("ROOT_IMAGE_ESTIMATED", kRootImageEstimated,
             "the root feature was missing: its image was solved for")
      .value("ITERATION_LIMIT", kIterationLimit, "stopped by max_iterations or max_rounds")
      .value("SOLVER_FAILURE", kSolverFailure,
             "the solve could not start or failed (kept the initial values)")
      .finalize();

  py::class_<SolverOptions>(m, "SolverOptions", R"doc(
Options of the per-frame pose + camera solver (paper eq. 5). Keyword arguments
set fields by name; see docs/solver.md for what each does.)doc")
      .def(py::init(
          [](const py::kwargs& kwargs) { return OptionsFromKwargs<SolverOptions>(kwargs, "SolverOptions"); }))
      .def_readwrite("prior_weight", &SolverOptions::prior_weight,
                     "omega of eq. 5 (per rad^2, normalised units^2)")
      .def_property(
          "loss", [](const SolverOptions& o) { return kLoss.Name(o.loss); },
          [](SolverOptions& o, const std::string& v) { o.loss = kLoss.Parse("loss", v); },
          "'none', 'huber' or 'cauchy'")
      .def_readwrite("loss_scale", &SolverOptions::loss_scale, "robust loss scale, normalised image units")
      .def_readwrite("focal_length", &SolverOptions::focal_length,
                     "clip-wide focal length in normalised units; math.inf = weak perspective")
      .def_readwrite("estimate_focal_length", &SolverOptions::estimate_focal_length,
                     "estimate the clip-wide focal length (focal_length is then ignored)")
      .def_readwrite("focal_search_min", &SolverOptions::focal_search_min,
                     "shortest focal length the estimate considers, normalised units")
      .def_property(
          "strategy", [](const SolverOptions& o) { return kStrategy.Name(o.strategy); },
          [](SolverOptions& o, const std::string& v) { o.strategy = kStrategy.Parse("strategy", v); },
          "'joint' (camera and body together, default), 'alternating' (Fig. 4) or 'camera_only' (the body "
          "stays at the reference pose)")
      .def_property(
          "backend", [](const SolverOptions& o) { return kBackend.Name(o.backend); },
          [](SolverOptions& o, const std::string& v) { o.backend = kBackend.Parse("backend", v); },
          "'lm' (our structured Levenberg-Marquardt, default) or 'ceres' (ceres::Problem and "
          "ceres::Solve on the same objective)")
      .def_readwrite("max_rounds", &SolverOptions::max_rounds)
      .def_readwrite("round_tolerance", &SolverOptions::round_tolerance)
      .def_readwrite("max_iterations", &SolverOptions::max_iterations)
      .def_readwrite("function_tolerance", &SolverOptions::function_tolerance)
      .def_readwrite("gradient_tolerance", &SolverOptions::gradient_tolerance)
      .def_readwrite("parameter_tolerance", &SolverOptions::parameter_tolerance)
      .def_readwrite("num_threads", &SolverOptions::num_threads, "0 = all cores")
      .def_readwrite("warm_start", &SolverOptions::warm_start)
      .def_readwrite("warm_start_chunk", &SolverOptions::warm_start_chunk)
      .def("__copy__", [](const SolverOptions& o) { return o; })
      .def("validate", [](const SolverOptions& o) { return o.Validate(); }, "'' if valid, else the problem");

  m.def(
      "solver_dof_count", [](const Skeleton& s) { return SolverDofCount(s); }, py::arg("skeleton"),
      "Length of the solver's DOF vector: the skeleton's DOF map without root translation.");

  m.def(
      "solve_frames",
      [](std::shared_ptr<Skeleton> skeleton, const py::object& reference, const py::object& features,
         const py::object& weights, const std::vector<int>& points, const SolverOptions& options,
         const py::object& initial_cameras) {
        if (!skeleton) throw InvalidArgument("skeleton must not be None");
        const py::ssize_t nj = skeleton->num_joints();
        const py::ssize_t np = static_cast<py::ssize_t>(points.size());
        Array ref = AsArray(reference, "reference_rotations", {-1, nj, 4}, "unit quaternions (w, x, y, z)");
        const py::ssize_t nf = ref.shape(0);
        Array feat = AsArray(features, "features", {nf, np, 2}, "normalised image coordinates", false);
        Array w = AsArray(weights, "confidences", {nf, np}, "feature confidences (0 = missing)");
        PoseProblem p;
        p.skeleton = skeleton;
        p.points = points;
        p.num_frames = static_cast<int>(nf);
        p.reference = ToQuats(ref);
        p.features.assign(feat.data(), feat.data() + feat.size());
        p.weights.assign(w.data(), w.data() + w.size());
        if (!initial_cameras.is_none()) {
          Array c =
              AsArray(initial_cameras, "initial_cameras", {nf, 6}, "per frame r (3), gamma, root image (2)");
          p.initial_cameras.resize(nf);
          for (py::ssize_t f = 0; f < nf; ++f) {
            const double* v = c.data() + 6 * f;
            p.initial_cameras[f].rotation = Vec3(v[0], v[1], v[2]);
            p.initial_cameras[f].gamma = v[3];
            p.initial_cameras[f].root_image = Vec2(v[4], v[5]);
          }
        }
        // Missing features may hold NaN; the solver never reads them.
        for (size_t i = 0; i < p.weights.size(); ++i) {
          if (p.weights[i] == 0.0) p.features[2 * i] = p.features[2 * i + 1] = 0.0;
        }
        SolverSummary summary;
        std::vector<FrameSolution> results;
        {
          py::gil_scoped_release release;
          results = SolveFrames(options, p, &summary);
        }
        const py::ssize_t n = SolverDofCount(*skeleton);
        Array theta({nf, n}), root({nf, py::ssize_t{4}}), cam_r({nf, py::ssize_t{3}}), gamma({nf}),
            root_image({nf, py::ssize_t{2}}), error({nf}), initial_error({nf}), time({nf}),
            start({nf, py::ssize_t{6}}), objective({nf});
        py::array_t<int> iterations(nf), rounds(nf);
        py::array_t<uint32_t> flags(nf);
        py::list initial_camera;
        for (py::ssize_t f = 0; f < nf; ++f) {
          const FrameSolution& r = results[f];
          std::copy(r.theta.begin(), r.theta.end(), theta.mutable_data() + f * n);
          QuatToWxyz(r.root_rotation, root.mutable_data() + 4 * f);
          cam_r.mutable_data()[3 * f] = r.camera.rotation.x;
          cam_r.mutable_data()[3 * f + 1] = r.camera.rotation.y;
          cam_r.mutable_data()[3 * f + 2] = r.camera.rotation.z;
          gamma.mutable_data()[f] = r.camera.gamma;
          root_image.mutable_data()[2 * f] = r.camera.root_image.x;
          root_image.mutable_data()[2 * f + 1] = r.camera.root_image.y;
          const Camera& c0 = r.initial_camera_value;
          const double start_row[6] = {c0.rotation.x, c0.rotation.y,   c0.rotation.z,
                                       c0.gamma,      c0.root_image.x, c0.root_image.y};
          std::copy(start_row, start_row + 6, start.mutable_data() + 6 * f);
          error.mutable_data()[f] = r.error;
          objective.mutable_data()[f] = r.objective;
          initial_error.mutable_data()[f] = r.initial_error;
          time.mutable_data()[f] = r.time_seconds;
          iterations.mutable_data()[f] = r.iterations;
          rounds.mutable_data()[f] = r.rounds;
          flags.mutable_data()[f] = r.flags;
          initial_camera.append(InitialCameraName(r.initial_camera));
        }
        py::dict out;
        out["theta"] = theta;
        out["root_rotations"] = root;
        out["camera_rotations"] = cam_r;
        out["gammas"] = gamma;
        out["root_images"] = root_image;
        out["errors"] = error;
        out["initial_cameras"] = start;
        out["objectives"] = objective;
        out["focal_length"] = summary.focal_length;
        out["initial_errors"] = initial_error;
        out["times"] = time;
        out["iterations"] = iterations;
        out["rounds"] = rounds;
        out["flags"] = flags;
        out["initial_camera"] = initial_camera;
        out["report"] = summary.BriefReport();
        out["total_seconds"] = summary.total_seconds;
        out["num_threads"] = summary.num_threads;
        return out;
      },
      py::arg("skeleton"), py::arg("reference_rotations"), py::arg("features"), py::arg("confidences"),
      py::arg("points"), py::arg("options"), py::arg("initial_cameras") = py::none(),
      "Low-level entry of motionrecon.solver.solve_frames (use that).");

  m.def(
      "project",
      [](const py::object& points_obj, const py::object& rotation_obj, double gamma,
         const py::object& root_obj, double focal) {
        bool batched = false;
        Array pts = AsMaybeBatched(points_obj, "points", {3}, "root-relative positions in metres", &batched);
        Array r = AsArray(rotation_obj, "rotation", {3}, "a camera rotation vector");
        Array root = AsArray(root_obj, "root_image", {2}, "the root's image position");
        Camera c;
        c.rotation = Vec3(r.data()[0], r.data()[1], r.data()[2]);
        c.gamma = gamma;
        c.root_image = Vec2(root.data()[0], root.data()[1]);
        const py::ssize_t n = batched ? pts.shape(0) : 1;
        Array out(batched ? std::vector<py::ssize_t>{n, 2} : std::vector<py::ssize_t>{2});
        for (py::ssize_t i = 0; i < n; ++i) {
          Vec2 u;
          const double* p = pts.data() + 3 * i;
          if (!Project(c, focal, Vec3(p[0], p[1], p[2]), &u)) {
            throw InvalidArgument("project: point " + std::to_string(i) + " is not in front of the camera");
          }
          out.mutable_data()[2 * i] = u.x;
          out.mutable_data()[2 * i + 1] = u.y;
        }
        return out;
      },
      py::arg("points"), py::arg("rotation"), py::arg("gamma"), py::arg("root_image"),
      py::arg("focal_length") = kWeakPerspective,
      "Project root-relative points (3,) or (N, 3) with the reduced camera (camera.h): (2,) or (N, 2).");
}

}  // namespace motionrecon::bindings
