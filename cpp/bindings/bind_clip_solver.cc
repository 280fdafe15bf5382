// Bindings of clip_solver.h (the whole-clip solve).
#include <pybind11/stl.h>

#include "motionrecon/clip_solver.h"
#include "numpy_util.h"

namespace motionrecon::bindings {
namespace {

const Names<RobustLoss> kLoss{
    "ClipSolverOptions",
    {{"none", RobustLoss::kNone}, {"huber", RobustLoss::kHuber}, {"cauchy", RobustLoss::kCauchy}}};
const Names<ClipBackend> kBackend{"ClipSolverOptions",
                                  {{"structured", ClipBackend::kStructured}, {"ceres", ClipBackend::kCeres}}};

}  // namespace

void BindClipSolver(py::module_& m) {
  py::class_<ClipSolverOptions>(m, "ClipSolverOptions", R"doc(
Options of the whole-clip solve (docs/reconstruct.md): eq. 5's weights, and the
physical scales of the temporal and contact terms. Keyword arguments set fields by name.)doc")
      .def(py::init([](const py::kwargs& kwargs) {
        return OptionsFromKwargs<ClipSolverOptions>(kwargs, "ClipSolverOptions");
      }))
      .def_property(
          "backend", [](const ClipSolverOptions& o) { return kBackend.Name(o.backend); },
          [](ClipSolverOptions& o, const std::string& v) { o.backend = kBackend.Parse("backend", v); },
          "'structured' (our Levenberg-Marquardt, default) or 'ceres' (ceres::Solve, the reference)")
      .def_readwrite("prior_weight", &ClipSolverOptions::prior_weight, "omega of eq. 5")
      .def_readwrite("prior_robust_angle", &ClipSolverOptions::prior_robust_angle,
                     "radians beyond which a joint's prior grows linearly (0: quadratic)")
      .def_property(
          "loss", [](const ClipSolverOptions& o) { return kLoss.Name(o.loss); },
          [](ClipSolverOptions& o, const std::string& v) { o.loss = kLoss.Parse("loss", v); },
          "'none', 'huber' or 'cauchy'")
      .def_readwrite("loss_scale", &ClipSolverOptions::loss_scale, "normalised image units")
      .def_readwrite(
          "feature_sigma", &ClipSolverOptions::feature_sigma,
          "normalised image units: a quantity one sigma off costs as much as a feature this far off")
      .def_readwrite("pose_accel_sigma", &ClipSolverOptions::pose_accel_sigma,
                     "rad/s^2 of the correction theta")
      .def_readwrite("camera_accel_sigma", &ClipSolverOptions::camera_accel_sigma, "rad/s^2 of the camera")
      .def_readwrite("camera_tilt_rate_sigma", &ClipSolverOptions::camera_tilt_rate_sigma,
                     "rad/s of the pitch's sine: how fast the camera tilts")
      .def_readwrite("camera_heading_rate_sigma", &ClipSolverOptions::camera_heading_rate_sigma,
                     "rad/s of the heading change's sine: how fast the camera pans about the vertical")
      .def_readwrite("camera_roll_sigma", &ClipSolverOptions::camera_roll_sigma,
                     "rad: how far from level the camera may roll")
      .def_readwrite("distance_accel_sigma", &ClipSolverOptions::distance_accel_sigma,
                     "1/s^2 of gamma relative to its mean")
      .def_readwrite("root_image_accel_sigma", &ClipSolverOptions::root_image_accel_sigma,
                     "normalised image units / s^2")
      .def_readwrite("root_accel_sigma", &ClipSolverOptions::root_accel_sigma,
                     "m/s^2 of the root's world path")
      .def_readwrite("contact_sigma", &ClipSolverOptions::contact_sigma,
                     "m a contact point may leave its anchor")
      .def_readwrite("contact_height_sigma", &ClipSolverOptions::contact_height_sigma,
                     "m an anchor may sit from the reference's height for its point")
      .def_readwrite("max_iterations", &ClipSolverOptions::max_iterations)
      .def_readwrite("linear_tolerance", &ClipSolverOptions::linear_tolerance,
                     "structured backend: conjugate gradients stop at this relative residual")
      .def_readwrite("linear_iterations", &ClipSolverOptions::linear_iterations,
                     "structured backend: conjugate-gradient iterations per step")
      .def_readwrite("function_tolerance", &ClipSolverOptions::function_tolerance)
      .def_readwrite("estimate_focal_length", &ClipSolverOptions::estimate_focal_length,
                     "the focal length one more unknown, started at the given one (1/f in [0, "
                     "1 / min_focal_length])")
      .def_readwrite("min_focal_length", &ClipSolverOptions::min_focal_length,
                     "normalised units: the shortest focal length an estimate may take")
      .def_readwrite("num_threads", &ClipSolverOptions::num_threads,
                     "structured backend: threads for the per-frame work (0: all cores)")
      .def_readwrite("proportion_sigma", &ClipSolverOptions::proportion_sigma,
                     "log scale: how far a group of offsets (offset_groups) may be from the skeleton's")
      .def("__copy__", [](const ClipSolverOptions& o) { return o; })
      .def("validate", [](const ClipSolverOptions& o) { return o.Validate(); });

  m.def(
      "solve_clip",
      [](std::shared_ptr<Skeleton> skeleton, const py::object& reference, const py::object& features,
         const py::object& weights, const std::vector<int>& points, const py::object& theta,
         const py::object& cameras, const py::object& root_positions,
         const std::vector<std::tuple<int, int, int, double>>& contacts, double frame_time,
         double focal_length, const ClipSolverOptions& options, const std::vector<int>& offset_groups,
         const std::vector<double>& log_scales, const py::object& prior_scales,
         const py::object& prior_spread) {
        if (!skeleton) throw InvalidArgument("skeleton must not be None");
        const py::ssize_t nj = skeleton->num_joints();
        const py::ssize_t np = static_cast<py::ssize_t>(points.size());
        const py::ssize_t nd = SolverDofCount(*skeleton);
        Array ref = AsArray(reference, "reference_rotations", {-1, nj, 4}, "unit quaternions (w, x, y, z)");
        const py::ssize_t nf = ref.shape(0);
        Array feat = AsArray(features, "features", {nf, np, 2}, "normalised image coordinates", false);
        Array w = AsArray(weights, "confidences", {nf, np}, "feature confidences (0 = missing)");
        Array th = AsArray(theta, "theta", {nf, nd}, "the solver DOF vector of every frame");
        Array cam = AsArray(cameras, "cameras", {nf, 6}, "per frame r (3), gamma, root image (2)");
        Array root = AsArray(root_positions, "root_positions", {nf, 3}, "world root positions, metres");
        ClipProblem p;
        p.skeleton = skeleton;
        p.points = points;
        p.num_frames = static_cast<int>(nf);
        p.frame_time = frame_time;
        p.focal_length = focal_length;
        p.reference = ToQuats(ref);
        p.features.assign(feat.data(), feat.data() + feat.size());
        p.weights.assign(w.data(), w.data() + w.size());
        for (size_t i = 0; i < p.weights.size(); ++i) {
          if (p.weights[i] == 0.0) p.features[2 * i] = p.features[2 * i + 1] = 0.0;  // NaN where missing
        }
        p.theta.assign(th.data(), th.data() + th.size());
        p.cameras.resize(nf);
        for (py::ssize_t f = 0; f < nf; ++f) {
          const double* v = cam.data() + 6 * f;
          p.cameras[f].rotation = Vec3(v[0], v[1], v[2]);
          p.cameras[f].gamma = v[3];
          p.cameras[f].root_image = Vec2(v[4], v[5]);
        }
        p.root_positions.assign(root.data(), root.data() + root.size());
        for (const auto& [point, first, last, height] : contacts)
          p.contacts.push_back({point, first, last, height});
        p.offset_groups = offset_groups;
        p.log_scales = log_scales;
        if (!prior_scales.is_none()) {
          Array ps =
              AsArray(prior_scales, "prior_scales", {nf, nj}, "factors on the prior per frame and joint");
          p.prior_scales.assign(ps.data(), ps.data() + ps.size());
        }
        if (!prior_spread.is_none()) {
          Array e = AsArray(prior_spread, "prior_spread", {nf, nd}, "the reference timing's spread per DOF");
          p.prior_spread.assign(e.data(), e.data() + e.size());
        }
        ClipResult r;
        {
          py::gil_scoped_release release;
          r = SolveClip(options, p);
        }
        Array theta_out({nf, nd}), cams({nf, py::ssize_t{6}}), roots({nf, py::ssize_t{3}}), errors({nf}),
            anchors({static_cast<py::ssize_t>(p.contacts.size()), py::ssize_t{3}});
        std::copy(r.theta.begin(), r.theta.end(), theta_out.mutable_data());
        for (py::ssize_t f = 0; f < nf; ++f) {
          const Camera& c = r.cameras[f];
          const double row[6] = {c.rotation.x, c.rotation.y,   c.rotation.z,
                                 c.gamma,      c.root_image.x, c.root_image.y};
          std::copy(row, row + 6, cams.mutable_data() + 6 * f);
        }
        std::copy(r.root_positions.begin(), r.root_positions.end(), roots.mutable_data());
        std::copy(r.errors.begin(), r.errors.end(), errors.mutable_data());
        std::copy(r.anchors.begin(), r.anchors.end(), anchors.mutable_data());
        py::dict out;
        out["theta"] = theta_out;
        out["cameras"] = cams;
        out["root_positions"] = roots;
        out["errors"] = errors;
        out["anchors"] = anchors;
        out["focal_length"] = r.focal_length;
        out["initial_cost"] = r.initial_cost;
        out["final_cost"] = r.final_cost;
        out["iterations"] = r.iterations;
        out["converged"] = r.converged;
        out["seconds"] = r.seconds;
        out["report"] = r.report;
        out["log_scales"] = r.log_scales;
        return out;
      },
      py::arg("skeleton"), py::arg("reference_rotations"), py::arg("features"), py::arg("confidences"),
      py::arg("points"), py::arg("theta"), py::arg("cameras"), py::arg("root_positions"), py::arg("contacts"),
      py::arg("frame_time"), py::arg("focal_length"), py::arg("options"),
      py::arg("offset_groups") = std::vector<int>(), py::arg("log_scales") = std::vector<double>(),
      py::arg("prior_scales") = py::none(), py::arg("prior_spread") = py::none(),
      "Low-level entry of motionrecon.clip.solve_clip (use that). contacts: (point, first frame, last frame, "
      "height). offset_groups: per skeleton point its offset's group of the estimated proportions (-1: "
      "none; empty: proportions held), log_scales: where they start. prior_scales: (frames, joints) "
      "factors on the prior's weight (None: 1). prior_spread: (frames, solver DOF) the reference "
      "timing's spread of each joint's pose in prior sigmas (None: none).");
}

}  // namespace motionrecon::bindings
