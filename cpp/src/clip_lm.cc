// The structured Levenberg-Marquardt (clip_lm.h): its set-up (the unknowns, the
// scales of the terms, the start, what is held fixed) and its iterations, each
// assembling the terms (clip_lm_terms.cc) and taking a damped step
// (clip_lm_step.cc) that is kept only if it lowers the objective.
#include "clip_lm.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <sstream>
#include <string>

#include "clip_costs.h"
#include "clip_lm_solver.h"
#include "cost_functions.h"
#include "motionrecon/status.h"

namespace motionrecon::internal {

ClipLmSolver::ClipLmSolver(const ClipSolverOptions& o, const ClipProblem& p) : o_(o), p_(p) {
  nf_ = p.num_frames;
  np_ = static_cast<int>(p.points.size());
  nj_ = p.skeleton->num_joints();
  skel_ = std::make_shared<const Skeleton>(WithoutRootTranslation(*p.skeleton));
  nd_ = skel_->dof_map().num_dofs();
  m_ = nd_ + kY;
  nc_ = static_cast<int>(p.contacts.size());
  threads_ = ResolveThreads(o.num_threads);
  const DofMap& dm = skel_->dof_map();
  for (int j = 0; j < nj_; ++j) {
    if (dm.joint_dofs(j) > 0) {
      blocks_.push_back({dm.joint_offset(j), dm.joint_dofs(j)});
      block_joints_.push_back(j);
    }
  }
  // The DOF above a point, ascending.
  auto dofs_above = [&](int point) {
    const JointBlocks jb = JointBlocks::Above(*skel_, point, nullptr);
    std::vector<int> dofs;
    for (size_t b = 0; b < jb.offsets.size(); ++b) {
      for (int k = 0; k < jb.sizes[b]; ++k) dofs.push_back(jb.offsets[b] + k);
    }
    std::sort(dofs.begin(), dofs.end());
    return dofs;
  };
  // The columns of each feature: the DOF above its point, then r, gamma and the root image.
  for (int s = 0; s < np_; ++s) {
    std::vector<int> cols = dofs_above(p.points[s]);
    for (int k = 0; k < 6; ++k) cols.push_back(nd_ + k);
    if (cols.size() > 64) throw InvalidArgument("ClipProblem: a feature point moves with more than 58 DOF");
    columns_.push_back(std::move(cols));
  }
  for (const ClipContact& k : p.contacts) contact_dofs_.push_back(dofs_above(k.point));
  // Kinematics of each frame: feature points, then contact points.
  std::vector<std::vector<int>> pts(nf_, p.points);
  contacts_.resize(nf_);
  for (int c = 0; c < nc_; ++c) {
    const ClipContact& k = p.contacts[c];
    for (int f = k.first_frame; f <= k.last_frame; ++f) {
      int slot = -1;
      for (size_t i = 0; i < pts[f].size(); ++i) {
        if (pts[f][i] == k.point) slot = static_cast<int>(i);
      }
      if (slot < 0) {
        slot = static_cast<int>(pts[f].size());
        pts[f].push_back(k.point);
      }
      contacts_[f].push_back({slot, c, k.height});
    }
  }
  // The shared unknowns: the anchors, the proportions' log scales, then 1/f when it is free
  // (the last two seen by every frame).
  free_focal_ = o.estimate_focal_length;
  inverse_focal_max_ = 1.0 / o.min_focal_length;
  for (int g : p.offset_groups) ng_ = std::max(ng_, g + 1);
  prop0_ = kA * nc_;
  ns_ = kA * nc_ + ng_ + (free_focal_ ? 1 : 0);
  shared_cols_.resize(nf_);
  for (int f = 0; f < nf_; ++f) {
    for (const Contact& ct : contacts_[f]) {
      for (int q = 0; q < kA; ++q) shared_cols_[f].push_back(kA * ct.index + q);
    }
    for (int g = 0; g < ng_; ++g) shared_cols_[f].push_back(prop0_ + g);
    if (free_focal_) shared_cols_[f].push_back(ns_ - 1);
  }
  kin_.resize(nf_);
  for (int f = 0; f < nf_; ++f) {
    std::vector<Quat> base(p.reference.begin() + static_cast<size_t>(f) * nj_,
                           p.reference.begin() + static_cast<size_t>(f + 1) * nj_);
    kin_[f] = std::make_unique<FrameKinematics>(skel_, std::move(base), pts[f]);
  }
  // Scales of eq. clip_solver.h.
  const double dt2 = p.frame_time * p.frame_time;
  const double sf = o.feature_sigma;
  gamma_mean_ = 0.0;
  for (const Camera& c : p.cameras) gamma_mean_ += c.gamma / nf_;
  s_pose_ = sf / (o.pose_accel_sigma * dt2);
  s_cam_ = sf / (o.camera_accel_sigma * dt2);
  s_gamma_ = sf / (o.distance_accel_sigma * dt2 * gamma_mean_);
  s_image_ = sf / (o.root_image_accel_sigma * dt2);
  s_root_ = sf / (o.root_accel_sigma * dt2);
  s_contact_ = sf / o.contact_sigma;
  s_height_ = sf / o.contact_height_sigma;
  s_roll_ = sf / o.camera_roll_sigma;
  s_tilt_ = std::isfinite(o.camera_tilt_rate_sigma) ? sf / (o.camera_tilt_rate_sigma * p.frame_time) : 0.0;
  s_heading_ =
      std::isfinite(o.camera_heading_rate_sigma) ? sf / (o.camera_heading_rate_sigma * p.frame_time) : 0.0;
  s_prop_ = sf / o.proportion_sigma;
  // Start.
  theta_ = p.theta;
  y_.assign(static_cast<size_t>(nf_) * kY, 0.0);
  for (int f = 0; f < nf_; ++f) {
    const Camera& c = p.cameras[f];
    const Vec3 r = QuatLog(QuatExp(c.rotation));
    double* y = &y_[static_cast<size_t>(f) * kY];
    y[0] = r.x, y[1] = r.y, y[2] = r.z, y[3] = c.gamma, y[4] = c.root_image.x, y[5] = c.root_image.y;
    y[6] = p.root_positions[3 * f], y[7] = p.root_positions[3 * f + 1], y[8] = p.root_positions[3 * f + 2];
  }
  shared_.assign(static_cast<size_t>(ns_), 0.0);
  if (free_focal_) shared_[ns_ - 1] = std::clamp(FocalToInverse(p.focal_length), 0.0, inverse_focal_max_);
  for (int g = 0; g < ng_; ++g) shared_[prop0_ + g] = p.log_scales.empty() ? 0.0 : p.log_scales[g];
  if (ng_ > 0) offset_groups_ = std::make_unique<OffsetGroups>(skel_, p.offset_groups);
  ApplyProportions(shared_);
  for (int c = 0; c < nc_; ++c) {
    const ClipContact& k = p.contacts[c];
    double sx = 0.0, sz = 0.0;
    for (int f = k.first_frame; f <= k.last_frame; ++f) {
      kin_[f]->Update(&theta_[static_cast<size_t>(f) * nd_]);
      for (const Contact& ct : contacts_[f]) {
        if (ct.index != c) continue;
        const Vec3 q = kin_[f]->position(ct.frame_slot);
        sx += y_[f * kY + 6] + q.x;
        sz += y_[f * kY + 8] + q.z;
      }
    }
    const double count = k.last_frame - k.first_frame + 1;
    shared_[kA * c] = sx / count, shared_[kA * c + 1] = k.height, shared_[kA * c + 2] = sz / count;
  }
  // Fixed unknowns: the root path without a contact of two frames or more (one-frame
  // contacts leave a slope of the whole path free), and the first frame's horizontal root
  // position (the gauge: shifting every root and anchor sideways changes nothing).
  for (const ClipContact& k : p.contacts) {
    if (k.last_frame > k.first_frame) root_free_ = true;
  }
  fixed_.assign(static_cast<size_t>(nf_) * kY, 0);
  for (int f = 0; f < nf_; ++f) {
    for (int j = 6; j < 9; ++j) fixed_[f * kY + j] = root_free_ ? 0 : 1;
  }
  if (root_free_) fixed_[6] = fixed_[8] = 1;
  n_theta_ = static_cast<size_t>(nf_) * nd_;
  n_y_ = static_cast<size_t>(nf_) * kY;
  n_all_ = n_theta_ + n_y_ + ns_;
}

ClipResult ClipLmSolver::Run() {
  const auto start = std::chrono::steady_clock::now();
  ClipResult out;
  steps_.resize(nf_);
  yy_.resize(nf_);
  double cost = Cost(theta_, y_, shared_);
  if (!std::isfinite(cost))
    throw InvalidArgument("the whole-clip solve cannot start: a feature point is behind its camera");
  out.initial_cost = cost;
  double lambda = 1e-4, nu = 2.0;
  int iterations = 0, successful = 0;
  std::string why = "iteration limit";
  bool need_assembly = true;
  for (; iterations < o_.max_iterations; ++iterations) {
    if (need_assembly) {
      if (Assemble() < 1e-10) {
        why = "gradient tolerance";
        out.converged = true;
        break;
      }
      need_assembly = false;
    }
    Vector delta;
    double model;
    if (!Step(lambda, &delta, &model)) {  // a factorisation failed: more damping
      lambda *= nu, nu *= 2.0;
      continue;
    }
    std::vector<double> theta2 = theta_, y2 = y_, shared2 = shared_;
    for (size_t i = 0; i < n_theta_; ++i) theta2[i] += delta(i);
    for (size_t i = 0; i < n_y_; ++i) y2[i] += fixed_[i] ? 0.0 : delta(n_theta_ + i);
    for (int c = 0; c < ns_; ++c) shared2[c] += delta(n_theta_ + n_y_ + c);
    // 1/f held in its range: the step projected onto it (the cost then decides, as always).
    if (free_focal_) shared2[ns_ - 1] = std::clamp(shared2[ns_ - 1], 0.0, inverse_focal_max_);
    const double cost2 = Cost(theta2, y2, shared2);
    const double change = cost - cost2;
    if (std::isfinite(cost2) && change > 0.0) {
      const double rho = model > 0.0 ? change / model : 1.0;
      theta_.swap(theta2), y_.swap(y2), shared_.swap(shared2);
      cost = cost2;
      ++successful;
      lambda *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3));
      nu = 2.0;
      need_assembly = true;
      if (change <= o_.function_tolerance * cost) {
        ++iterations;
        why = "function tolerance";
        out.converged = true;
        break;
      }
    } else {
      lambda *= nu;
      nu *= 2.0;
      if (lambda > 1e16) {
        why = "no step lowers the objective";
        out.converged = true;  // at a minimum to the precision of the model
        break;
      }
    }
  }
  out.final_cost = cost;
  out.iterations = iterations;
  // Results.
  out.theta = theta_;
  out.cameras.resize(nf_);
  out.root_positions.resize(static_cast<size_t>(nf_) * 3);
  for (int f = 0; f < nf_; ++f) {
    const double* y = &y_[static_cast<size_t>(f) * kY];
    Camera& c = out.cameras[f];
    c.rotation = QuatLog(QuatExp(Vec3(y[0], y[1], y[2])));
    c.gamma = y[3];
    c.root_image = Vec2(y[4], y[5]);
    for (int k = 0; k < 3; ++k) out.root_positions[3 * f + k] = y[6 + k];
  }
  out.anchors.resize(3 * nc_);
  for (int c = 0; c < nc_; ++c) {
    for (int q = 0; q < kA; ++q) out.anchors[3 * c + q] = shared_[kA * c + q];
  }
  out.focal_length = free_focal_ ? EstimatedFocal(shared_[ns_ - 1]) : p_.focal_length;
  out.log_scales.assign(shared_.begin() + prop0_, shared_.begin() + prop0_ + ng_);
  ApplyProportions(shared_);  // (the last evaluation may have been a rejected step's)
  // Eq. 13 per frame (unweighted, no loss).
  out.errors.assign(nf_, 0.0);
  for (int f = 0; f < nf_; ++f) {
    kin_[f]->Update(&theta_[static_cast<size_t>(f) * nd_]);
    const Camera& c = out.cameras[f];
    for (int s = 0; s < np_; ++s) {
      if (p_.weights[static_cast<size_t>(f) * np_ + s] <= 0.0) continue;
      const double* obs = &p_.features[(static_cast<size_t>(f) * np_ + s) * 2];
      Vec2 u;
      if (!Project(c, out.focal_length, kin_[f]->position(s), &u)) {
        out.errors[f] = kInf;
        break;
      }
      out.errors[f] += (obs[0] - u.x) * (obs[0] - u.x) + (obs[1] - u.y) * (obs[1] - u.y);
    }
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::ostringstream rep;
  rep << "structured LM: " << iterations << " iterations (" << successful << " successful), cost "
      << out.initial_cost << " -> " << out.final_cost << ", " << why;
  out.report = rep.str();
  return out;
}

void ClipLmSolver::ApplyProportions(const std::vector<double>& shared) {
  if (ng_ == 0) return;
  for (int f = 0; f < nf_; ++f) offset_groups_->Apply(&shared[prop0_], kin_[f].get());
}

std::vector<double> ClipLmSolver::Unknowns() const {
  std::vector<double> x(theta_);
  x.insert(x.end(), y_.begin(), y_.end());
  x.insert(x.end(), shared_.begin(), shared_.end());
  return x;
}

double ClipLmSolver::CostAndGradient(const std::vector<double>& x, std::vector<double>* gradient) {
  theta_.assign(x.begin(), x.begin() + n_theta_);
  y_.assign(x.begin() + n_theta_, x.begin() + n_theta_ + n_y_);
  shared_.assign(x.begin() + n_theta_ + n_y_, x.end());
  steps_.resize(nf_);
  yy_.resize(nf_);
  Assemble();
  gradient->assign(n_all_, 0.0);
  for (int f = 0; f < nf_; ++f) {
    for (int k = 0; k < nd_; ++k) (*gradient)[static_cast<size_t>(f) * nd_ + k] = steps_[f].g(k);
    for (int k = 0; k < kY; ++k) (*gradient)[n_theta_ + f * kY + k] = steps_[f].g(nd_ + k);
  }
  for (int c = 0; c < ns_; ++c) (*gradient)[n_theta_ + n_y_ + c] = g_shared_[c];
  return Cost(theta_, y_, shared_);
}

ClipResult SolveClipStructured(const ClipSolverOptions& options, const ClipProblem& problem) {
  ClipLmSolver s(options, problem);
  return s.Run();
}

}  // namespace motionrecon::internal
