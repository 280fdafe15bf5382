#include "motionrecon/pose_solver.h"

#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <cmath>
#include <sstream>
#include <thread>

#include "motionrecon/cost_functions.h"
#include "motionrecon/status.h"

namespace motionrecon {
namespace {

constexpr double kPi = 3.14159265358979323846;

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Everything a frame solve needs, shared read-only between threads.
struct Shared {
  const PoseSolverOptions& options;
  const PoseProblem& problem;
  SkeletonPtr solver_skeleton;  // DOF map without root translation
  int num_dofs;
  int root_slot;                 // index in problem.points of the root joint, or -1
  std::vector<int> torso_slots;  // slots of pelvis + hips (the paper's 3 points), may be partial
  std::vector<int> fallback_slots;  // other torso points for the initial camera
};

const double* Feature(const PoseProblem& p, int frame, int slot) {
  return &p.features[(static_cast<size_t>(frame) * p.points.size() + slot) * 2];
}
double Weight(const PoseProblem& p, int frame, int slot) {
  return p.weights[static_cast<size_t>(frame) * p.points.size() + slot];
}

// Camera-relevant feature count: the root feature carries no information
// once it fixes the root image, and costs two unknowns when missing.
bool EnoughFeatures(const Shared& sh, int frame) {
  int present = 0;
  for (size_t s = 0; s < sh.problem.points.size(); ++s) {
    if (static_cast<int>(s) != sh.root_slot && Weight(sh.problem, frame, s) > 0.0) ++present;
  }
  const bool root_present = sh.root_slot >= 0 && Weight(sh.problem, frame, sh.root_slot) > 0.0;
  return root_present ? present >= 2 : present >= 3;
}

std::unique_ptr<ceres::LossFunction> MakeLoss(const PoseSolverOptions& o, double weight) {
  ceres::LossFunction* rho = nullptr;
  if (o.loss == RobustLoss::kHuber) rho = new ceres::HuberLoss(o.loss_scale);
  if (o.loss == RobustLoss::kCauchy) rho = new ceres::CauchyLoss(o.loss_scale);
  if (rho == nullptr && weight == 1.0) return nullptr;
  return std::make_unique<ceres::ScaledLoss>(rho, weight, ceres::TAKE_OWNERSHIP);
}

// The per-frame least-squares problem of eq. 5 over (theta, r, gamma[, root image]).
class FrameProblem {
 public:
  FrameProblem(const Shared& sh, int frame, const std::vector<int>& slots, bool with_prior)
      : sh_(sh), frame_(frame) {
    const PoseProblem& p = sh.problem;
    std::vector<Quat> base(p.reference.begin() + static_cast<size_t>(frame) * p.skeleton->num_joints(),
                           p.reference.begin() + static_cast<size_t>(frame + 1) * p.skeleton->num_joints());
    std::vector<int> points;
    for (int s : slots) points.push_back(p.points[s]);
    kin_ = std::make_unique<FrameKinematics>(sh.solver_skeleton, std::move(base), points);
    root_present_ = sh.root_slot >= 0 && Weight(p, frame, sh.root_slot) > 0.0;
    const Vec2 root_image = root_present_ ? Vec2(Feature(p, frame, sh.root_slot)[0], Feature(p, frame, sh.root_slot)[1])
                                          : Vec2(0.0);
    theta.assign(sh.num_dofs, 0.0);
    ceres::Problem::Options po;
    po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
    problem_ = std::make_unique<ceres::Problem>(po);
    for (size_t i = 0; i < slots.size(); ++i) {
      const int s = slots[i];
      if (s == sh.root_slot || Weight(p, frame, s) <= 0.0) continue;
      const double* f = Feature(p, frame, s);
      auto* cost = new FeatureCost(kin_.get(), static_cast<int>(i), Vec2(f[0], f[1]), sh.options.focal_length,
                                   !root_present_, root_image);
      auto loss = MakeLoss(sh.options, Weight(p, frame, s));
      if (root_present_) {
        problem_->AddResidualBlock(cost, loss.release(), theta.data(), rotation, &gamma);
      } else {
        problem_->AddResidualBlock(cost, loss.release(), theta.data(), rotation, &gamma, root_image_param);
      }
      ++num_features_;
    }
    if (with_prior && sh.num_dofs > 0) {
      problem_->AddResidualBlock(new PriorCost(sh.num_dofs, sh.options.prior_weight), nullptr, theta.data());
    }
    if (num_features_ > 0) {
      problem_->SetParameterLowerBound(&gamma, 0, 1e-9);
      const auto& lo = sh.options.lower_bounds;
      const auto& hi = sh.options.upper_bounds;
      for (size_t k = 0; k < lo.size(); ++k) {
        if (std::isfinite(lo[k])) problem_->SetParameterLowerBound(theta.data(), k, lo[k]);
        if (std::isfinite(hi[k])) problem_->SetParameterUpperBound(theta.data(), k, hi[k]);
      }
    }
    if (root_present_) root_image_param[0] = root_image.x, root_image_param[1] = root_image.y;
  }

  int num_features() const { return num_features_; }
  bool root_present() const { return root_present_; }

  // 1/2 sum of squared (robustified, weighted) residuals; false if invalid.
  bool Objective(double* value) {
    return problem_->Evaluate(ceres::Problem::EvaluateOptions(), value, nullptr, nullptr, nullptr);
  }

  void SetCamera(const Camera& c) {
    rotation[0] = c.rotation.x, rotation[1] = c.rotation.y, rotation[2] = c.rotation.z;
    gamma = c.gamma;
    if (!root_present_) root_image_param[0] = c.root_image.x, root_image_param[1] = c.root_image.y;
  }
  Camera GetCamera() const {
    Camera c;
    c.rotation = Vec3(rotation[0], rotation[1], rotation[2]);
    c.gamma = gamma;
    c.root_image = Vec2(root_image_param[0], root_image_param[1]);
    return c;
  }

  // One Levenberg-Marquardt solve with the given blocks free.
  ceres::Solver::Summary Solve(bool body, bool camera) {
    auto set = [&](double* block, bool variable) {
      if (!problem_->HasParameterBlock(block)) return;
      if (variable) problem_->SetParameterBlockVariable(block);
      else problem_->SetParameterBlockConstant(block);
    };
    set(theta.data(), body);
    set(rotation, camera);
    set(&gamma, camera);
    if (!root_present_) set(root_image_param, camera);
    ceres::Solver::Options so;
    so.linear_solver_type = sh_.options.dense_solver == DenseSolver::kQr ? ceres::DENSE_QR
                                                                        : ceres::DENSE_NORMAL_CHOLESKY;
    so.max_num_iterations = sh_.options.max_iterations;
    so.function_tolerance = sh_.options.function_tolerance;
    so.gradient_tolerance = sh_.options.gradient_tolerance;
    so.parameter_tolerance = sh_.options.parameter_tolerance;
    so.num_threads = 1;
    so.logging_type = ceres::SILENT;
    so.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(so, problem_.get(), &summary);
    return summary;
  }

  FrameKinematics& kinematics() { return *kin_; }

  std::vector<double> theta;
  double rotation[3] = {0.0, 0.0, 0.0};
  double gamma = 1.0;
  double root_image_param[2] = {0.0, 0.0};

 private:
  const Shared& sh_;
  int frame_;
  std::unique_ptr<FrameKinematics> kin_;
  std::unique_ptr<ceres::Problem> problem_;
  bool root_present_ = false;
  int num_features_ = 0;
};

// eq. 13 over the present features of a frame, at theta and camera.
double FrameError(const Shared& sh, int frame, const std::vector<double>& theta, const Camera& cam) {
  const PoseProblem& p = sh.problem;
  const int nj = p.skeleton->num_joints();
  std::vector<Quat> base(p.reference.begin() + static_cast<size_t>(frame) * nj,
                         p.reference.begin() + static_cast<size_t>(frame + 1) * nj);
  FkWorkspace ws(*sh.solver_skeleton);
  PoseWithDofs(*sh.solver_skeleton, Vec3(0.0), base.data(), theta.empty() ? nullptr : theta.data(), &ws);
  double e = 0.0;
  for (size_t s = 0; s < p.points.size(); ++s) {
    if (Weight(p, frame, s) <= 0.0) continue;
    Vec2 u;
    if (!Project(cam, sh.options.focal_length, ws.positions[p.points[s]], &u)) return INFINITY;
    const double* f = Feature(p, frame, s);
    e += (f[0] - u.x) * (f[0] - u.x) + (f[1] - u.y) * (f[1] - u.y);
  }
  return e;
}

// Paper 5.3: the camera from the pelvis and both hips of the reference pose,
// by least squares, from several starting orientations; among the local
// minima (a weak-perspective view of three points has a mirror ambiguity),
// the one that best explains all the frame's features. Falls back to other
// torso points. Returns false if the frame has too few of them.
bool InitialCameraOf(const Shared& sh, int frame, Camera* out, InitialCamera* source) {
  const PoseProblem& p = sh.problem;
  const bool root_present = sh.root_slot >= 0 && Weight(p, frame, sh.root_slot) > 0.0;
  auto present = [&](const std::vector<int>& slots) {
    std::vector<int> out_slots;
    for (int s : slots) {
      if (Weight(p, frame, s) > 0.0 && s != sh.root_slot) out_slots.push_back(s);
    }
    return out_slots;
  };
  std::vector<int> use = present(sh.torso_slots);
  *source = InitialCamera::kPelvisAndHips;
  const size_t needed = root_present ? 2 : 3;
  if (!root_present || use.size() < 2) {
    *source = InitialCamera::kTorsoPoints;
    std::vector<int> all = sh.torso_slots;
    all.insert(all.end(), sh.fallback_slots.begin(), sh.fallback_slots.end());
    use = present(all);
  }
  if (use.size() < needed) return false;
  FrameProblem fit(sh, frame, use, false);
  // Scale guess: root-relative spread in 3D (reference pose) over its spread in 2D.
  fit.kinematics().Update(fit.theta.data());
  Vec2 centre = root_present ? Vec2(Feature(p, frame, sh.root_slot)[0], Feature(p, frame, sh.root_slot)[1]) : Vec2(0.0);
  if (!root_present) {
    for (int s : use) centre += Vec2(Feature(p, frame, s)[0], Feature(p, frame, s)[1]) / double(use.size());
  }
  double spread3 = 0.0, spread2 = 0.0;
  for (size_t i = 0; i < use.size(); ++i) {
    spread3 += glm::dot(fit.kinematics().position(i), fit.kinematics().position(i));
    const Vec2 d = Vec2(Feature(p, frame, use[i])[0], Feature(p, frame, use[i])[1]) - centre;
    spread2 += glm::dot(d, d);
  }
  const double gamma0 = spread2 > 1e-12 ? std::sqrt(spread3 / spread2) : 1.0;
  // All features at the reference pose, to choose between the candidates.
  std::vector<int> everything(p.points.size());
  for (size_t s = 0; s < everything.size(); ++s) everything[s] = static_cast<int>(s);
  FrameProblem judge(sh, frame, everything, false);
  double best = INFINITY;
  for (int yaw = 0; yaw < 8; ++yaw) {
    for (double pitch : {0.0, 0.5}) {
      Camera start;
      const Quat q = QuatExp(Vec3(pitch, 0.0, 0.0)) * QuatExp(Vec3(0.0, yaw * kPi / 4, 0.0));
      start.rotation = QuatLog(q);
      start.gamma = gamma0;
      start.root_image = centre;
      fit.SetCamera(start);
      fit.Solve(false, true);
      judge.SetCamera(fit.GetCamera());
      double value;
      if (judge.Objective(&value) && value < best) {
        best = value;
        *out = fit.GetCamera();
      }
    }
  }
  return std::isfinite(best);
}

// Camera halfway (by fraction t) between two cameras.
Camera Interpolate(const Camera& a, const Camera& b, double t) {
  Camera c;
  c.rotation = QuatLog(Slerp(QuatExp(a.rotation), QuatExp(b.rotation), t));
  c.gamma = (1.0 - t) * a.gamma + t * b.gamma;
  c.root_image = (1.0 - t) * a.root_image + t * b.root_image;
  return c;
}

// Fills the frames without a value (has[f] false) from the nearest frames
// that have one (interpolating between two, copying at the ends).
void FillCameras(std::vector<Camera>* cams, std::vector<char>* has) {
  const int n = static_cast<int>(cams->size());
  std::vector<int> known;
  for (int f = 0; f < n; ++f) {
    if ((*has)[f]) known.push_back(f);
  }
  if (known.empty()) return;
  for (int f = 0; f < n; ++f) {
    if ((*has)[f]) continue;
    auto it = std::lower_bound(known.begin(), known.end(), f);
    if (it == known.begin()) {
      (*cams)[f] = (*cams)[*it];
    } else if (it == known.end()) {
      (*cams)[f] = (*cams)[known.back()];
    } else {
      const int b = *it, a = *(it - 1);
      (*cams)[f] = Interpolate((*cams)[a], (*cams)[b], double(f - a) / double(b - a));
    }
  }
}

void SolveFrame(const Shared& sh, int frame, const Camera& initial, const std::vector<double>* warm_theta,
                FrameResult* r) {
  const auto start = Clock::now();
  std::vector<int> all(sh.problem.points.size());
  for (size_t s = 0; s < all.size(); ++s) all[s] = static_cast<int>(s);
  FrameProblem fp(sh, frame, all, true);
  fp.SetCamera(initial);
  r->initial_error = FrameError(sh, frame, fp.theta, initial);
  if (warm_theta) fp.theta = *warm_theta;
  if (!fp.root_present()) r->flags |= kRootImageEstimated;
  const PoseSolverOptions& o = sh.options;
  bool converged = false, limited = false, failed = false;
  auto account = [&](const ceres::Solver::Summary& s) {
    r->iterations += static_cast<int>(s.iterations.size()) - 1;
    converged = s.termination_type == ceres::CONVERGENCE;
    limited |= s.termination_type == ceres::NO_CONVERGENCE;
    failed |= !s.IsSolutionUsable();
  };
  if (o.strategy == SolveStrategy::kJoint) {
    account(fp.Solve(true, true));
    r->rounds = 1;
  } else {
    double previous = INFINITY;
    fp.Objective(&previous);
    for (int round = 0; round < o.max_rounds; ++round) {
      account(fp.Solve(false, true));
      account(fp.Solve(true, false));
      r->rounds = round + 1;
      double value = INFINITY;
      fp.Objective(&value);
      if (!(previous - value > o.round_tolerance * std::max(previous, 1e-300))) break;
      previous = value;
      if (round + 1 == o.max_rounds) limited = true;
    }
  }
  r->theta = fp.theta;
  r->camera = fp.GetCamera();
  if (failed) {
    r->flags |= kSolverFailure;
    r->theta.assign(sh.num_dofs, 0.0);
    r->camera = initial;
  }
  if (converged && !failed) r->flags |= kConverged;
  if (limited) r->flags |= kIterationLimit;
  r->error = FrameError(sh, frame, r->theta, r->camera);
  r->time_seconds = Seconds(start, Clock::now());
}

}  // namespace

int SolverDofCount(const Skeleton& skeleton) {
  const DofMap& m = skeleton.dof_map();
  return m.num_dofs() - (m.root_translation() ? 3 : 0);
}

std::string PoseSolverOptions::Validate(int num_dofs) const {
  auto bad = [](const char* field, const std::string& what) {
    return std::string("PoseSolverOptions.") + field + ": " + what;
  };
  if (!(prior_weight >= 0.0) || !std::isfinite(prior_weight)) return bad("prior_weight", "must be a finite number >= 0");
  if (loss != RobustLoss::kNone && (!(loss_scale > 0.0) || !std::isfinite(loss_scale))) {
    return bad("loss_scale", "must be > 0 (normalised image units) for a robust loss");
  }
  if (!(focal_length > 0.0)) return bad("focal_length", "must be > 0 (normalised units) or infinity (weak perspective)");
  if (max_rounds < 1) return bad("max_rounds", "must be >= 1");
  if (max_iterations < 1) return bad("max_iterations", "must be >= 1");
  if (!(round_tolerance >= 0.0)) return bad("round_tolerance", "must be >= 0");
  if (!(function_tolerance >= 0.0) || !(gradient_tolerance >= 0.0) || !(parameter_tolerance >= 0.0)) {
    return bad("function_tolerance/gradient_tolerance/parameter_tolerance", "must be >= 0");
  }
  if (num_threads < 0) return bad("num_threads", "must be >= 0 (0 = all cores)");
  if (warm_start_chunk < 1) return bad("warm_start_chunk", "must be >= 1");
  for (const auto* b : {&lower_bounds, &upper_bounds}) {
    if (!b->empty() && static_cast<int>(b->size()) != num_dofs) {
      return bad(b == &lower_bounds ? "lower_bounds" : "upper_bounds",
                 "must be empty or have one value per solver DOF (" + std::to_string(num_dofs) + ")");
    }
  }
  if (lower_bounds.empty() != upper_bounds.empty()) return bad("lower_bounds", "give both bounds or neither");
  for (size_t k = 0; k < lower_bounds.size(); ++k) {
    if (std::isnan(lower_bounds[k]) || std::isnan(upper_bounds[k]) || !(lower_bounds[k] <= 0.0) ||
        !(upper_bounds[k] >= 0.0)) {
      return bad("lower_bounds", "DOF " + std::to_string(k) +
                                     ": bounds must satisfy lower <= 0 <= upper (the reference pose is feasible)");
    }
  }
  return "";
}

std::string PoseProblem::Validate() const {
  if (!skeleton) return "PoseProblem.skeleton: is null";
  const int nj = skeleton->num_joints();
  const size_t np = points.size();
  if (num_frames < 1) return "PoseProblem.num_frames: must be >= 1";
  if (np == 0) return "PoseProblem.points: no feature points";
  for (size_t i = 0; i < np; ++i) {
    if (points[i] < 0 || points[i] >= skeleton->num_points()) {
      return "PoseProblem.points[" + std::to_string(i) + "]: not a point of the skeleton";
    }
    for (size_t k = 0; k < i; ++k) {
      if (points[k] == points[i]) return "PoseProblem.points: '" + skeleton->point_name(points[i]) + "' is listed twice";
    }
  }
  if (reference.size() != static_cast<size_t>(num_frames) * nj) {
    return "PoseProblem.reference: expected frames x joints = " + std::to_string(num_frames) + " x " +
           std::to_string(nj) + " rotations, got " + std::to_string(reference.size());
  }
  if (features.size() != static_cast<size_t>(num_frames) * np * 2) {
    return "PoseProblem.features: expected frames x points x 2 values";
  }
  if (weights.size() != static_cast<size_t>(num_frames) * np) return "PoseProblem.weights: expected frames x points values";
  for (size_t i = 0; i < reference.size(); ++i) {
    const Quat& q = reference[i];
    const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    if (!std::isfinite(n) || std::abs(n - 1.0) > 1e-6) {
      return "PoseProblem.reference[frame " + std::to_string(i / nj) + ", joint '" + skeleton->joint_name(i % nj) +
             "']: not a unit quaternion";
    }
  }
  bool any = false;
  for (int f = 0; f < num_frames; ++f) {
    for (size_t s = 0; s < np; ++s) {
      const double w = weights[f * np + s];
      const std::string where = "[frame " + std::to_string(f) + ", point '" + skeleton->point_name(points[s]) + "']";
      if (!(w >= 0.0) || !std::isfinite(w)) return "PoseProblem.weights" + where + ": must be finite and >= 0";
      if (w > 0.0) {
        any = true;
        if (!std::isfinite(features[(f * np + s) * 2]) || !std::isfinite(features[(f * np + s) * 2 + 1])) {
          return "PoseProblem.features" + where + ": not finite (give weight 0 for a missing feature)";
        }
      }
    }
  }
  if (!any) return "PoseProblem.weights: every feature of every frame is missing";
  return "";
}

std::string PoseSolverSummary::BriefReport() const {
  std::ostringstream s;
  s << "PoseSolver: " << num_frames << " frames, " << num_converged << " converged, " << num_flagged
    << " flagged; eq. 13 error min " << error_min << " max " << error_max << " mean " << error_mean << "; "
    << total_seconds * 1e3 << " ms on " << num_threads << " thread" << (num_threads == 1 ? "" : "s");
  return s.str();
}

std::vector<FrameResult> SolvePoses(const PoseSolverOptions& options, const PoseProblem& problem,
                                    PoseSolverSummary* summary) {
  if (std::string e = problem.Validate(); !e.empty()) throw InvalidArgument(e);
  const int num_dofs = SolverDofCount(*problem.skeleton);
  if (std::string e = options.Validate(num_dofs); !e.empty()) throw InvalidArgument(e);
  const auto start = Clock::now();
  Shared sh{options, problem, std::make_shared<const Skeleton>(WithoutRootTranslation(*problem.skeleton)),
            num_dofs, -1, {}, {}};
  const Skeleton& skel = *problem.skeleton;
  auto slot_of = [&](int point) {
    auto it = std::find(problem.points.begin(), problem.points.end(), point);
    return it == problem.points.end() ? -1 : static_cast<int>(it - problem.points.begin());
  };
  sh.root_slot = slot_of(0);
  auto slot_named = [&](const char* name) {
    const int p = skel.FindPoint(name);
    return p < 0 ? -1 : slot_of(p);
  };
  if (sh.root_slot >= 0) sh.torso_slots.push_back(sh.root_slot);
  for (const char* hip : {"LeftUpLeg", "RightUpLeg"}) {
    if (int s = slot_named(hip); s >= 0) sh.torso_slots.push_back(s);
  }
  for (const char* t : {"Spine", "Spine1", "Neck", "LeftArm", "RightArm", "LeftShoulder", "RightShoulder", "Neck1",
                        "Head"}) {
    if (int s = slot_named(t); s >= 0) sh.fallback_slots.push_back(s);
  }
  if (sh.torso_slots.size() < 3 && sh.fallback_slots.empty()) {
    // Not a CMU-named skeleton: the torso is the feature points nearest the root in the rest pose.
    const auto rest = skel.RestPositions();
    std::vector<std::pair<double, int>> by_distance;
    for (size_t s = 0; s < problem.points.size(); ++s) {
      if (static_cast<int>(s) == sh.root_slot) continue;
      by_distance.push_back({glm::length(rest[problem.points[s]] - rest[0]), static_cast<int>(s)});
    }
    std::sort(by_distance.begin(), by_distance.end());
    for (const auto& [d, s] : by_distance) {
      if (d < 0.01) continue;
      (sh.torso_slots.size() < 3 ? sh.torso_slots : sh.fallback_slots).push_back(s);
      if (sh.fallback_slots.size() >= 4) break;
    }
  }

  const int nf = problem.num_frames;
  int threads = options.num_threads > 0 ? options.num_threads
                                        : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  threads = std::min(threads, nf);
  auto parallel = [&](int count, auto&& body) {
    std::atomic<int> next{0};
    std::exception_ptr error;
    std::mutex error_mutex;
    auto worker = [&] {
      for (int i = next++; i < count; i = next++) {
        try {
          body(i);
        } catch (...) {
          std::lock_guard<std::mutex> lock(error_mutex);
          if (!error) error = std::current_exception();
        }
      }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    if (error) std::rethrow_exception(error);
  };

  // 1. Initial cameras (paper 5.3), then fallbacks from the nearest frames.
  std::vector<FrameResult> results(nf);
  std::vector<Camera> cameras(nf);
  std::vector<char> has_camera(nf, 0), enough(nf, 0);
  parallel(nf, [&](int f) {
    enough[f] = EnoughFeatures(sh, f);
    if (!enough[f]) return;
    InitialCamera source;
    if (InitialCameraOf(sh, f, &cameras[f], &source)) {
      has_camera[f] = 1;
      results[f].initial_camera = source;
    }
  });
  std::vector<char> has_initial = has_camera;
  FillCameras(&cameras, &has_initial);
  for (int f = 0; f < nf; ++f) {
    if (enough[f] && !has_camera[f]) {
      results[f].initial_camera = InitialCamera::kNeighbourFrame;
      results[f].flags |= kCameraFallback;
    } else if (results[f].initial_camera == InitialCamera::kTorsoPoints) {
      results[f].flags |= kCameraFallback;
    }
  }
  const bool any_camera = std::any_of(has_camera.begin(), has_camera.end(), [](char c) { return c != 0; });
  if (!any_camera) {
    throw InvalidArgument("PoseProblem: no frame has enough torso features (pelvis and hips, or three torso "
                          "points) to initialise the camera");
  }

  // 2. Solve the frames: independently, or in fixed chunks when warm-starting
  // (the result never depends on the number of threads).
  const int chunk = options.warm_start ? options.warm_start_chunk : 1;
  const int num_chunks = (nf + chunk - 1) / chunk;
  parallel(num_chunks, [&](int c) {
    const std::vector<double>* warm = nullptr;
    Camera previous_camera;
    bool have_previous = false;
    for (int f = c * chunk; f < std::min(nf, (c + 1) * chunk); ++f) {
      FrameResult& r = results[f];
      if (!enough[f]) continue;
      const Camera init = (options.warm_start && have_previous) ? previous_camera : cameras[f];
      SolveFrame(sh, f, init, warm, &r);
      if (!(r.flags & kSolverFailure)) {
        warm = &r.theta;
        previous_camera = r.camera;
        have_previous = true;
      }
    }
  });

  // 3. Frames with too few features: reference pose, interpolated camera.
  std::vector<Camera> solved(nf);
  std::vector<char> has_solved(nf, 0);
  for (int f = 0; f < nf; ++f) {
    if (enough[f]) solved[f] = results[f].camera, has_solved[f] = 1;
  }
  FillCameras(&solved, &has_solved);
  const int nj = skel.num_joints();
  for (int f = 0; f < nf; ++f) {
    FrameResult& r = results[f];
    if (!enough[f]) {
      r.flags |= kTooFewFeatures;
      r.theta.assign(num_dofs, 0.0);
      r.camera = solved[f];
      r.error = r.initial_error = FrameError(sh, f, r.theta, r.camera);
    }
    const Quat base = problem.reference[static_cast<size_t>(f) * nj];
    const DofMap& dm = sh.solver_skeleton->dof_map();
    r.root_rotation = dm.joint_dofs(0) > 0 ? base * QuatExp(dm.JointIncrement(0, r.theta.data())) : base;
  }

  if (summary) {
    *summary = PoseSolverSummary();
    summary->num_frames = nf;
    summary->num_threads = threads;
    double sum = 0.0;
    int n = 0;
    for (const FrameResult& r : results) {
      if (r.flags & kConverged) ++summary->num_converged;
      if (r.flags & (kTooFewFeatures | kSolverFailure)) {
        ++summary->num_flagged;
        continue;
      }
      summary->error_min = n == 0 ? r.error : std::min(summary->error_min, r.error);
      summary->error_max = n == 0 ? r.error : std::max(summary->error_max, r.error);
      sum += r.error;
      ++n;
    }
    summary->error_mean = n ? sum / n : 0.0;
    summary->total_seconds = Seconds(start, Clock::now());
  }
  return results;
}

}  // namespace motionrecon
