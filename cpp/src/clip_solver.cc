#include "motionrecon/clip_solver.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <memory>

#include "clip_costs.h"
#include "clip_lm.h"
#include "cost_functions.h"
#include "motionrecon/status.h"

namespace motionrecon {
namespace {

// The same rotation with |r| <= pi.
Vec3 ShortArcVector(const Vec3& r) { return QuatLog(QuatExp(r)); }

std::string Positive(const char* name, double v) {
  if (v > 0.0 && std::isfinite(v)) return "";
  return std::string("ClipSolverOptions.") + name + ": must be a finite number > 0, got " + std::to_string(v);
}

}  // namespace

std::string ClipSolverOptions::Validate() const {
  if (!(prior_weight >= 0.0) || !std::isfinite(prior_weight)) {
    return "ClipSolverOptions.prior_weight: must be a finite number >= 0";
  }
  for (const auto& [name, v] : {std::pair<const char*, double>{"loss_scale", loss_scale},
                                {"feature_sigma", feature_sigma},
                                {"pose_accel_sigma", pose_accel_sigma},
                                {"camera_accel_sigma", camera_accel_sigma},
                                {"distance_accel_sigma", distance_accel_sigma},
                                {"root_image_accel_sigma", root_image_accel_sigma},
                                {"root_accel_sigma", root_accel_sigma},
                                {"contact_sigma", contact_sigma},
                                {"contact_height_sigma", contact_height_sigma},
                                {"camera_roll_sigma", camera_roll_sigma}}) {
    const std::string m = Positive(name, v);
    if (!m.empty()) return m;
  }
  // (The range a ClipProblem's focal length may have, so that an estimate can start the next
  // solve.)
  if (!(min_focal_length >= 1e-3 && min_focal_length <= 1e6)) {
    return "ClipSolverOptions.min_focal_length: must be in [1e-3, 1e6] normalised units, got " +
           std::to_string(min_focal_length);
  }
  if (!(camera_tilt_rate_sigma > 0.0)) {
    return "ClipSolverOptions.camera_tilt_rate_sigma: must be a number > 0 (infinity: no term), got " +
           std::to_string(camera_tilt_rate_sigma);
  }
  if (!(camera_heading_rate_sigma > 0.0)) {
    return "ClipSolverOptions.camera_heading_rate_sigma: must be a number > 0 (infinity: no term), got " +
           std::to_string(camera_heading_rate_sigma);
  }
  if (!(proportion_sigma > 0.0 && proportion_sigma <= kMaxProportionSigma)) {
    return "ClipSolverOptions.proportion_sigma: must be a log scale in (0, " +
           std::to_string(kMaxProportionSigma) +
           "] (looser, the overall size, which only this prior holds, drifts)";
  }
  if (!(prior_robust_angle >= 0.0) || !std::isfinite(prior_robust_angle)) {
    return "ClipSolverOptions.prior_robust_angle: must be a finite angle >= 0 (0: quadratic prior)";
  }
  if (max_iterations < 0) return "ClipSolverOptions.max_iterations: must be >= 0";
  if (num_threads < 0) return "ClipSolverOptions.num_threads: must be >= 0 (0 = all cores)";
  if (linear_iterations < 0) return "ClipSolverOptions.linear_iterations: must be >= 0";
  if (!(linear_tolerance > 0.0 && linear_tolerance < 1.0)) {
    return "ClipSolverOptions.linear_tolerance: must be in (0, 1)";
  }
  if (!(function_tolerance >= 0.0) || !std::isfinite(function_tolerance)) {
    return "ClipSolverOptions.function_tolerance: must be a finite number >= 0";
  }
  return "";
}

std::string ClipProblem::Validate() const {
  if (!skeleton) return "ClipProblem.skeleton: is null";
  if (!(frame_time > 0.0) || !std::isfinite(frame_time))
    return "ClipProblem.frame_time: must be a finite time > 0 s";
  if (!(focal_length >= 1e-3) || (std::isfinite(focal_length) && focal_length > 1e6)) {
    return "ClipProblem.focal_length: must be in [1e-3, 1e6] (normalised units) or infinity (weak "
           "perspective)";
  }
  // The per-frame data have the per-frame solver's rules.
  PoseProblem p;
  p.skeleton = skeleton;
  p.points = points;
  p.num_frames = num_frames;
  p.reference = reference;
  p.features = features;
  p.weights = weights;
  p.initial_theta = theta;
  p.initial_cameras = cameras;
  std::string m = p.Validate();
  if (!m.empty()) return "ClipProblem" + m.substr(std::string("PoseProblem").size());
  const size_t n = static_cast<size_t>(SolverDofCount(*skeleton));
  if (theta.size() != static_cast<size_t>(num_frames) * n) {
    return "ClipProblem.theta: expected frames x solver DOF = " + std::to_string(num_frames) + " x " +
           std::to_string(n) + " values";
  }
  if (cameras.size() != static_cast<size_t>(num_frames)) return "ClipProblem.cameras: expected one per frame";
  if (root_positions.size() != static_cast<size_t>(num_frames) * 3) {
    return "ClipProblem.root_positions: expected frames x 3 values";
  }
  for (size_t i = 0; i < root_positions.size(); ++i) {
    if (!std::isfinite(root_positions[i]) || std::abs(root_positions[i]) > 1e6) {
      return "ClipProblem.root_positions[frame " + std::to_string(i / 3) + "]: not finite or beyond 1e6 m";
    }
  }
  for (size_t c = 0; c < contacts.size(); ++c) {
    const ClipContact& k = contacts[c];
    const std::string where = "ClipProblem.contacts[" + std::to_string(c) + "]";
    if (k.point < 0 || k.point >= skeleton->num_points())
      return where + ".point: not a point of the skeleton";
    if (k.first_frame < 0 || k.last_frame >= num_frames || k.first_frame > k.last_frame) {
      return where + ": frames " + std::to_string(k.first_frame) + ".." + std::to_string(k.last_frame) +
             " are not an interval of 0.." + std::to_string(num_frames - 1);
    }
    if (!std::isfinite(k.height) || std::abs(k.height) > 1e3)
      return where + ".height: not a finite height within 1000 m";
  }
  if (!offset_groups.empty()) {
    if (offset_groups.size() != static_cast<size_t>(skeleton->num_points())) {
      return "ClipProblem.offset_groups: expected one group per skeleton point (" +
             std::to_string(skeleton->num_points()) + "), got " + std::to_string(offset_groups.size());
    }
    int groups = 0;
    for (size_t i = 0; i < offset_groups.size(); ++i) {
      if (offset_groups[i] < -1 || offset_groups[i] >= kMaxOffsetGroups) {
        return "ClipProblem.offset_groups[" + std::to_string(i) + "]: must be -1 (none) or a group 0.." +
               std::to_string(kMaxOffsetGroups - 1);
      }
      groups = std::max(groups, offset_groups[i] + 1);
    }
    if (groups == 0) {
      return "ClipProblem.offset_groups: no offset is in a group (all -1); leave it empty to hold the "
             "proportions";
    }
    if (!log_scales.empty() && log_scales.size() != static_cast<size_t>(groups)) {
      return "ClipProblem.log_scales: expected one per offset group (" + std::to_string(groups) + ")";
    }
    for (size_t g = 0; g < log_scales.size(); ++g) {
      if (!std::isfinite(log_scales[g]) || std::abs(log_scales[g]) > 1.0)
        return "ClipProblem.log_scales[" + std::to_string(g) + "]: must be finite, within [-1, 1]";
    }
  } else if (!log_scales.empty()) {
    return "ClipProblem.log_scales: given without offset_groups";
  }
  if (!prior_scales.empty()) {
    const size_t want = static_cast<size_t>(num_frames) * static_cast<size_t>(skeleton->num_joints());
    if (prior_scales.size() != want) {
      return "ClipProblem.prior_scales: expected frames x joints = " + std::to_string(num_frames) + " x " +
             std::to_string(skeleton->num_joints()) + " values (empty: 1 everywhere), got " +
             std::to_string(prior_scales.size());
    }
    for (size_t i = 0; i < prior_scales.size(); ++i) {
      if (!(prior_scales[i] >= 0.0) || !std::isfinite(prior_scales[i])) {
        return "ClipProblem.prior_scales[frame " + std::to_string(i / skeleton->num_joints()) + ", joint " +
               std::to_string(i % skeleton->num_joints()) + "]: must be a finite factor >= 0";
      }
    }
  }
  if (!prior_spread.empty()) {
    const size_t n = static_cast<size_t>(SolverDofCount(*skeleton));
    if (prior_spread.size() != static_cast<size_t>(num_frames) * n) {
      return "ClipProblem.prior_spread: expected frames x solver DOF = " + std::to_string(num_frames) +
             " x " + std::to_string(n) + " values (empty: none), got " + std::to_string(prior_spread.size());
    }
    for (size_t i = 0; i < prior_spread.size(); ++i) {
      if (!std::isfinite(prior_spread[i])) {
        return "ClipProblem.prior_spread[frame " + std::to_string(i / n) + ", DOF " + std::to_string(i % n) +
               "]: must be finite";
      }
    }
  }
  return "";
}

ClipResult SolveClip(const ClipSolverOptions& options, const ClipProblem& problem) {
  const auto start = std::chrono::steady_clock::now();
  if (std::string m = options.Validate(); !m.empty()) throw InvalidArgument(m);
  if (std::string m = problem.Validate(); !m.empty()) throw InvalidArgument(m);
  if (options.backend == ClipBackend::kStructured) {
    ClipResult r = internal::SolveClipStructured(options, problem);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
  }

  const int nf = problem.num_frames;
  const int np = static_cast<int>(problem.points.size());
  const int nj = problem.skeleton->num_joints();
  auto solver_skeleton = std::make_shared<const Skeleton>(WithoutRootTranslation(*problem.skeleton));
  const int nd = solver_skeleton->dof_map().num_dofs();

  // Unknowns, where the solve starts.
  ClipResult out;
  out.theta = problem.theta;
  out.cameras = problem.cameras;
  out.root_positions = problem.root_positions;
  std::vector<double> rotation(3 * nf), gamma(nf), root_image(2 * nf);
  double gamma_mean = 0.0;
  for (int k = 0; k < nf; ++k) {
    const Camera& c = problem.cameras[k];
    const Vec3 r = ShortArcVector(c.rotation);
    rotation[3 * k] = r.x, rotation[3 * k + 1] = r.y, rotation[3 * k + 2] = r.z;
    gamma[k] = c.gamma;
    gamma_mean += c.gamma / nf;
    root_image[2 * k] = c.root_image.x, root_image[2 * k + 1] = c.root_image.y;
  }
  out.anchors.assign(problem.contacts.size() * 3, 0.0);
  std::vector<double> anchor(problem.contacts.size() * 3, 0.0);
  const bool free_focal = options.estimate_focal_length;
  const double inverse_focal_max = 1.0 / options.min_focal_length;
  double inverse_focal = std::clamp(FocalToInverse(problem.focal_length), 0.0, inverse_focal_max);

  // Per frame: the kinematics of its feature points and contact points.
  std::vector<std::vector<int>> frame_points(nf, problem.points);
  std::vector<std::vector<std::pair<size_t, int>>> frame_contacts(nf);  // (contact, slot)
  for (size_t c = 0; c < problem.contacts.size(); ++c) {
    const ClipContact& k = problem.contacts[c];
    for (int f = k.first_frame; f <= k.last_frame; ++f) {
      auto& pts = frame_points[f];
      int slot = -1;
      for (size_t i = 0; i < pts.size(); ++i) {
        if (pts[i] == k.point) slot = static_cast<int>(i);
      }
      if (slot < 0) {
        slot = static_cast<int>(pts.size());
        pts.push_back(k.point);
      }
      frame_contacts[f].push_back({c, slot});
    }
  }
  std::vector<std::unique_ptr<FrameKinematics>> kin(nf);
  for (int f = 0; f < nf; ++f) {
    std::vector<Quat> base(problem.reference.begin() + static_cast<size_t>(f) * nj,
                           problem.reference.begin() + static_cast<size_t>(f + 1) * nj);
    kin[f] = std::make_unique<FrameKinematics>(solver_skeleton, std::move(base), frame_points[f]);
  }
  // The proportions' log scales (with offset groups), one block shared by every frame.
  std::unique_ptr<OffsetGroups> proportions;
  std::vector<double> log_scales;
  if (!problem.offset_groups.empty()) {
    proportions = std::make_unique<OffsetGroups>(solver_skeleton, problem.offset_groups);
    log_scales = problem.log_scales;
    log_scales.resize(proportions->num_groups(), 0.0);
    for (int f = 0; f < nf; ++f) proportions->Apply(log_scales.data(), kin[f].get());
  }

  // Theta in one block per joint that carries DOF (clip_costs.h: JointBlocks).
  const DofMap& dm = solver_skeleton->dof_map();
  std::vector<std::pair<int, int>> joint_blocks;  // (offset, size)
  std::vector<int> block_joint;                   // the joint of each
  for (int j = 0; j < nj; ++j) {
    if (dm.joint_dofs(j) > 0) {
      joint_blocks.push_back({dm.joint_offset(j), dm.joint_dofs(j)});
      block_joint.push_back(j);
    }
  }
  double* theta = out.theta.data();
  auto th = [&](int f) { return theta + static_cast<size_t>(f) * nd; };

  // Forward kinematics once per frame and evaluation point, shared by the
  // frame's costs: Ceres writes the point into our memory, then calls this.
  struct Prepare : ceres::EvaluationCallback {
    std::vector<std::unique_ptr<FrameKinematics>>* kin;
    std::function<double*(int)> theta;
    OffsetGroups* proportions = nullptr;
    const double* log_scales = nullptr;
    void PrepareForEvaluation(bool, bool new_point) override {
      if (!new_point) return;
      for (size_t f = 0; f < kin->size(); ++f) {
        if (proportions) proportions->Apply(log_scales, (*kin)[f].get());
        (*kin)[f]->Update(theta(static_cast<int>(f)));
      }
    }
  } prepare;
  prepare.kin = &kin;
  prepare.theta = th;
  prepare.proportions = proportions.get();
  prepare.log_scales = log_scales.data();

  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::TAKE_OWNERSHIP;
  po.evaluation_callback = &prepare;
  ceres::Problem pr(po);
  auto blocks_above = [&](int f, int point) {
    JointBlocks jb = JointBlocks::Above(*solver_skeleton, point, th(f));
    std::vector<double*> params;
    for (int o : jb.offsets) params.push_back(th(f) + o);
    return std::make_pair(jb, params);
  };

  // Eq. 5 per frame: the features (the root's too: its image is an unknown) and the prior.
  std::vector<std::vector<std::pair<JointBlockFeatureCost*, std::vector<double*>>>> feature_costs(nf);
  for (int f = 0; f < nf; ++f) {
    for (const auto& [o, n] : joint_blocks) pr.AddParameterBlock(th(f) + o, n);
    pr.AddParameterBlock(&rotation[3 * f], 3);
    pr.AddParameterBlock(&gamma[f], 1);
    pr.AddParameterBlock(&root_image[2 * f], 2);
    for (int s = 0; s < np; ++s) {
      const double w = problem.weights[static_cast<size_t>(f) * np + s];
      if (w <= 0.0) continue;
      const double* p = &problem.features[(static_cast<size_t>(f) * np + s) * 2];
      auto [jb, params] = blocks_above(f, problem.points[s]);
      auto* cost = new JointBlockFeatureCost(kin[f].get(), jb, s, Vec2(p[0], p[1]), problem.focal_length,
                                             free_focal, proportions.get());
      ceres::LossFunction* rho = nullptr;
      if (options.loss == RobustLoss::kHuber) rho = new ceres::HuberLoss(options.loss_scale);
      if (options.loss == RobustLoss::kCauchy) rho = new ceres::CauchyLoss(options.loss_scale);
      ceres::LossFunction* loss =
          (rho == nullptr && w == 1.0) ? nullptr : new ceres::ScaledLoss(rho, w, ceres::TAKE_OWNERSHIP);
      params.push_back(&rotation[3 * f]);
      params.push_back(&gamma[f]);
      params.push_back(&root_image[2 * f]);
      if (free_focal) params.push_back(&inverse_focal);
      if (proportions) params.push_back(log_scales.data());
      pr.AddResidualBlock(cost, loss, params);
      feature_costs[f].push_back({cost, params});
    }
    if (options.prior_weight > 0.0) {
      for (size_t b = 0; b < joint_blocks.size(); ++b) {
        const auto [o, n] = joint_blocks[b];
        const double w = options.prior_weight * PriorScale(problem, f, block_joint[b]);
        if (w <= 0.0) continue;
        ceres::LossFunction* robust = nullptr;
        if (options.prior_robust_angle > 0.0)
          robust = new ceres::HuberLoss(std::sqrt(w) * options.prior_robust_angle);
        const double* e = PriorSpread(problem, f, o);
        if (e != nullptr) {
          pr.AddResidualBlock(new SpreadPriorCost(n, w, e), robust, th(f) + o);
        } else {
          pr.AddResidualBlock(new PriorCost(n, w), robust, th(f) + o);
        }
      }
    }
    pr.SetParameterLowerBound(&gamma[f], 0, 1e-6 * gamma_mean);
  }
  if (proportions) {  // near the skeleton's proportions
    const double s_prop = options.feature_sigma / options.proportion_sigma;
    pr.AddResidualBlock(new PriorCost(proportions->num_groups(), s_prop * s_prop), nullptr,
                        log_scales.data());
  }
  if (free_focal && pr.HasParameterBlock(&inverse_focal)) {
    pr.SetParameterLowerBound(&inverse_focal, 0, 0.0);
    pr.SetParameterUpperBound(&inverse_focal, 0, inverse_focal_max);
  }

  // A level camera, every frame.
  for (int f = 0; f < nf; ++f) {
    pr.AddResidualBlock(new CameraRollCost(options.feature_sigma / options.camera_roll_sigma), nullptr,
                        &rotation[3 * f]);
  }
  // Temporal terms: accelerations at equal steps dt, scale sigma_f / (sigma dt^2); the
  // camera's tilt and heading rates, sigma_f / (sigma dt).
  const double dt2 = problem.frame_time * problem.frame_time;
  const double sf = options.feature_sigma;
  for (int k = 0; k + 1 < nf && std::isfinite(options.camera_tilt_rate_sigma); ++k) {
    pr.AddResidualBlock(new CameraTiltRateCost(sf / (options.camera_tilt_rate_sigma * problem.frame_time)),
                        nullptr, &rotation[3 * k], &rotation[3 * (k + 1)]);
  }
  for (int k = 0; k + 1 < nf && std::isfinite(options.camera_heading_rate_sigma); ++k) {
    pr.AddResidualBlock(
        new CameraHeadingRateCost(sf / (options.camera_heading_rate_sigma * problem.frame_time)), nullptr,
        &rotation[3 * k], &rotation[3 * (k + 1)]);
  }
  if (nf >= 3) {
    for (int k = 1; k + 1 < nf; ++k) {
      for (const auto& [o, n] : joint_blocks) {
        pr.AddResidualBlock(new SecondDifferenceCost(n, sf / (options.pose_accel_sigma * dt2)), nullptr,
                            th(k - 1) + o, th(k) + o, th(k + 1) + o);
      }
      pr.AddResidualBlock(new RotationSecondDifferenceCost(sf / (options.camera_accel_sigma * dt2)), nullptr,
                          &rotation[3 * (k - 1)], &rotation[3 * k], &rotation[3 * (k + 1)]);
      pr.AddResidualBlock(new SecondDifferenceCost(1, sf / (options.distance_accel_sigma * dt2 * gamma_mean)),
                          nullptr, &gamma[k - 1], &gamma[k], &gamma[k + 1]);
      pr.AddResidualBlock(new SecondDifferenceCost(2, sf / (options.root_image_accel_sigma * dt2)), nullptr,
                          &root_image[2 * (k - 1)], &root_image[2 * k], &root_image[2 * (k + 1)]);
    }
  }

  // The root's world path and the contacts (only with contacts: without one
  // nothing but the path's smoothness would speak for it).
  double* root = out.root_positions.data();
  // Only a contact of two frames or more fixes the root path's slope (one-frame contacts
  // leave it free: the path stays where it started, as without contacts).
  bool root_free = false;
  for (const ClipContact& k : problem.contacts) root_free = root_free || k.last_frame > k.first_frame;
  if (!problem.contacts.empty()) {
    // Anchors start at the contact point's mean horizontal position.
    for (size_t c = 0; c < problem.contacts.size(); ++c) {
      const ClipContact& k = problem.contacts[c];
      double sx = 0.0, sz = 0.0;
      for (int f = k.first_frame; f <= k.last_frame; ++f) {
        int slot = -1;
        for (const auto& [cc, s] : frame_contacts[f]) {
          if (cc == c) slot = s;
        }
        kin[f]->Update(th(f));
        const Vec3 p = kin[f]->position(slot);
        sx += root[3 * f] + p.x;
        sz += root[3 * f + 2] + p.z;
      }
      const double count = k.last_frame - k.first_frame + 1;
      anchor[3 * c] = sx / count, anchor[3 * c + 1] = k.height, anchor[3 * c + 2] = sz / count;
    }
    const double s_contact = sf / options.contact_sigma;
    for (size_t c = 0; c < problem.contacts.size(); ++c) {
      pr.AddResidualBlock(new AnchorHeightCost(problem.contacts[c].height, sf / options.contact_height_sigma),
                          nullptr, &anchor[3 * c]);
    }
    for (int f = 0; f < nf; ++f) {
      pr.AddParameterBlock(root + 3 * f, 3);
      for (const auto& [c, slot] : frame_contacts[f]) {
        auto [jb, params] = blocks_above(f, problem.contacts[c].point);
        params.push_back(root + 3 * f);
        params.push_back(&anchor[3 * c]);
        if (proportions) params.push_back(log_scales.data());
        pr.AddResidualBlock(new ContactCost(kin[f].get(), jb, slot, s_contact, proportions.get()), nullptr,
                            params);
      }
    }
    if (nf >= 3 && root_free) {
      for (int k = 1; k + 1 < nf; ++k) {
        pr.AddResidualBlock(new SecondDifferenceCost(3, sf / (options.root_accel_sigma * dt2)), nullptr,
                            root + 3 * (k - 1), root + 3 * k, root + 3 * (k + 1));
      }
    }
    if (root_free) {
      // Gauge: shifting every root position and anchor sideways changes nothing;
      // the first frame keeps its horizontal position.
      pr.SetManifold(root, new ceres::SubsetManifold(3, {0, 2}));
    } else {
      for (int f = 0; f < nf; ++f) pr.SetParameterBlockConstant(root + 3 * f);
    }
  }

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  // Measured on a 49-frame clip (2262 unknowns): CXSparse 8 ms per iteration,
  // Eigen 9 ms, SuiteSparse (CHOLMOD) 22 ms; CGNR and Schur solvers slower still.
  so.sparse_linear_algebra_library_type = ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::CX_SPARSE)
                                              ? ceres::CX_SPARSE
                                              : ceres::EIGEN_SPARSE;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = options.function_tolerance;
  so.gradient_tolerance = 1e-10;
  so.parameter_tolerance = 1e-8;
  // One thread: a frame's cost functions share its FrameKinematics cache.
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &pr, &summary);
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  out.iterations = static_cast<int>(summary.iterations.size()) - 1;
  out.converged = summary.termination_type == ceres::CONVERGENCE;
  out.report = summary.BriefReport();
  if (!summary.IsSolutionUsable()) throw Error("the whole-clip solve failed: " + summary.message);

  for (int f = 0; f < nf; ++f) {
    Camera& c = out.cameras[f];
    c.rotation = ShortArcVector(Vec3(rotation[3 * f], rotation[3 * f + 1], rotation[3 * f + 2]));
    c.gamma = gamma[f];
    c.root_image = Vec2(root_image[2 * f], root_image[2 * f + 1]);
  }
  for (size_t c = 0; c < problem.contacts.size(); ++c) {
    for (int q = 0; q < 3; ++q) out.anchors[3 * c + q] = anchor[3 * c + q];
  }
  out.focal_length = free_focal ? internal::EstimatedFocal(inverse_focal) : problem.focal_length;
  out.log_scales = log_scales;
  // Eq. 13 per frame at the solution (unweighted, no loss).
  out.errors.assign(nf, 0.0);
  for (int f = 0; f < nf; ++f) {
    for (const auto& [cost, params] : feature_costs[f]) {
      double r[2];
      if (cost->Evaluate(params.data(), r, nullptr)) {
        out.errors[f] += r[0] * r[0] + r[1] * r[1];
      } else {
        out.errors[f] = std::numeric_limits<double>::infinity();
      }
    }
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace motionrecon
