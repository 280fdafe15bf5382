// The whole-clip objective (clip_solver.h) for the structured Levenberg-Marquardt:
// its value, and its gradient and Hessian gathered into per-frame blocks for the step.
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "clip_costs.h"
#include "clip_lm_solver.h"
#include "cost_functions.h"

namespace motionrecon::internal {
namespace {

// w rho(s) and w rho'(s) of a loss (Ceres' HuberLoss / CauchyLoss conventions).
void Loss(RobustLoss type, double a, double w, double s, double* rho, double* d1) {
  if (type == RobustLoss::kHuber && s > a * a) {
    const double r = std::sqrt(s);
    *rho = w * (2.0 * a * r - a * a);
    *d1 = w * a / r;
  } else if (type == RobustLoss::kCauchy) {
    *rho = w * a * a * std::log1p(s / (a * a));
    *d1 = w / (1.0 + s / (a * a));
  } else {
    *rho = w * s;
    *d1 = w;
  }
}

}  // namespace

double ClipLmSolver::FrameTerms(int f, const std::vector<double>& theta, const std::vector<double>& y,
                                const std::vector<double>& shared, FrameStep* step) {
  FrameKinematics& kin = *kin_[f];
  const double* t = &theta[static_cast<size_t>(f) * nd_];
  const double* yf = &y[static_cast<size_t>(f) * kY];
  kin.Update(t);
  Camera cam;
  cam.rotation = Vec3(yf[0], yf[1], yf[2]);
  cam.gamma = yf[3];
  cam.root_image = Vec2(yf[4], yf[5]);
  if (!(cam.gamma > 0.0)) return kInf;
  const Mat3 *rot, *jl;
  kin.CameraRotation(yf, &rot, &jl);
  const std::vector<Contact>& cts = contacts_[f];
  const int na = static_cast<int>(shared_cols_[f].size());
  const int focal_col = na - 1;  // the frame's shared unknown 1/f when it is free (its last)
  const int prop_col = kA * static_cast<int>(cts.size());  // its first log scale (after the anchors)
  const double focal = free_focal_ ? InverseToFocal(shared[ns_ - 1]) : p_.focal_length;
  // The Hessian goes straight into the elimination's order (FrameStep::hp): theta reversed,
  // then y, then the frame's shared unknowns; lower triangle, row-major.
  const int q = m_ + na;
  double* hp = nullptr;
  if (step) {
    step->q = q;
    step->hp.assign(static_cast<size_t>(q) * q, 0.0);
    step->g.setZero(m_);
    step->ga.setZero(na);
    hp = step->hp.data();
  }
  auto H = [&](int i, int j) -> double& {  // packed indices, either order
    return i >= j ? hp[static_cast<size_t>(i) * q + j] : hp[static_cast<size_t>(j) * q + i];
  };
  double cost = 0.0;
  double jrow[2][64];
  for (int s = 0; s < np_; ++s) {
    const double w = p_.weights[static_cast<size_t>(f) * np_ + s];
    if (w <= 0.0) continue;
    const double* obs = &p_.features[(static_cast<size_t>(f) * np_ + s) * 2];
    Vec2 u;
    ProjectionJacobians pj;
    if (!ProjectWith(*rot, *jl, cam, focal, kin.position(s), &u, step ? &pj : nullptr)) return kInf;
    const double r0 = obs[0] - u.x, r1 = obs[1] - u.y;
    double rho, d1;
    Loss(o_.loss, o_.loss_scale, w, r0 * r0 + r1 * r1, &rho, &d1);
    cost += 0.5 * rho;
    if (!step) continue;
    // The feature moves with the DOF above its point and the camera (r, gamma, root
    // image) only: its Jacobian and Hessian update touch those columns alone.
    const std::vector<int>& cols = columns_[s];
    const int nc = static_cast<int>(cols.size());
    const double* jp = kin.jacobian(s);
    for (int row = 0; row < 2; ++row) {
      const double a = pj.d_point[row][0], b = pj.d_point[row][1], c = pj.d_point[row][2];
      for (int i = 0; i < nc - 6; ++i) {
        const int k = cols[i];
        jrow[row][i] = -(a * jp[k] + b * jp[nd_ + k] + c * jp[2 * nd_ + k]);
      }
      for (int k = 0; k < 3; ++k) jrow[row][nc - 6 + k] = -pj.d_rotation[row][k];
      jrow[row][nc - 3] = -pj.d_gamma[row];
      jrow[row][nc - 2] = row == 0 ? -1.0 : 0.0;
      jrow[row][nc - 1] = row == 1 ? -1.0 : 0.0;
    }
    int pc[64];
    for (int b = 0; b < nc; ++b) pc[b] = Packed(cols[b]);
    for (int b = 0; b < nc; ++b) {
      const double w0 = d1 * jrow[0][b], w1 = d1 * jrow[1][b];
      for (int a = b; a < nc; ++a) H(pc[a], pc[b]) += w0 * jrow[0][a] + w1 * jrow[1][a];
      step->g(cols[b]) += w0 * r0 + w1 * r1;
    }
    // The residual's derivatives in the proportions' log scales (shared by every frame).
    double jg[2 * kMaxOffsetGroups];  // 2 x ng_
    if (ng_ > 0) {
      kin.FeatureOffsetGroupJacobian(s, pj.d_point, offset_groups_->groups(), ng_, jg);
      const double* jg1 = jg + ng_;
      for (int g = 0; g < ng_; ++g) {
        double* row = hp + static_cast<size_t>(m_ + prop_col + g) * q;
        const double w0 = d1 * jg[g], w1 = d1 * jg1[g];
        for (int b = 0; b < nc; ++b) row[pc[b]] += w0 * jrow[0][b] + w1 * jrow[1][b];
        for (int h = 0; h <= g; ++h) row[m_ + prop_col + h] += w0 * jg[h] + w1 * jg1[h];
        step->ga(prop_col + g) += w0 * r0 + w1 * r1;
      }
    }
    if (free_focal_) {
      // The residual's derivative in 1/f, coupling the frame with the shared unknown.
      const double j0 = -pj.d_inverse_focal[0], j1 = -pj.d_inverse_focal[1];
      double* row = hp + static_cast<size_t>(m_ + focal_col) * q;
      for (int b = 0; b < nc; ++b) row[pc[b]] += d1 * (jrow[0][b] * j0 + jrow[1][b] * j1);
      for (int g = 0; g < ng_; ++g) row[m_ + prop_col + g] += d1 * (jg[g] * j0 + jg[ng_ + g] * j1);
      row[m_ + focal_col] += d1 * (j0 * j0 + j1 * j1);
      step->ga(focal_col) += d1 * (j0 * r0 + j1 * r1);
    }
  }
  // A level camera (clip_costs.h: CameraRollCost).
  {
    double grad[3];
    const double r = s_roll_ * CameraRollCost::Roll(*rot, *jl, step ? grad : nullptr);
    cost += 0.5 * r * r;
    if (step) {
      for (int a = 0; a < 3; ++a) {
        step->g(nd_ + a) += s_roll_ * grad[a] * r;
        for (int b = 0; b <= a; ++b) H(nd_ + a, nd_ + b) += s_roll_ * s_roll_ * grad[a] * grad[b];
      }
    }
  }
  // The prior, per joint (Huber beyond prior_robust_angle), omega scaled per frame and joint;
  // with a spread e (the reference's timing) its precision is (I + e e^T)^-1 (SpreadPriorCost).
  for (size_t b = 0; b < blocks_.size(); ++b) {
    const auto [off, n] = blocks_[b];
    const double w = o_.prior_weight * PriorScale(p_, f, block_joints_[b]);
    const double* e = PriorSpread(p_, f, off);
    double pt[3];
    double s = 0.0, ee = 0.0;
    if (e != nullptr) {
      s = SpreadPriorCost::Precision(e, n, t + off, pt, &ee);
    } else {
      for (int k = 0; k < n; ++k) s += t[off + k] * t[off + k], pt[k] = t[off + k];
    }
    s *= w;
    double rho, d1;
    Loss(o_.prior_robust_angle > 0.0 ? RobustLoss::kHuber : RobustLoss::kNone,
         std::sqrt(w) * o_.prior_robust_angle, 1.0, s, &rho, &d1);
    cost += 0.5 * rho;
    if (!step) continue;
    for (int k = 0; k < n; ++k) {
      H(Packed(off + k), Packed(off + k)) += d1 * w;
      step->g(off + k) += d1 * w * pt[k];
    }
    if (e != nullptr) {
      for (int k = 0; k < n; ++k) {
        for (int l = 0; l <= k; ++l) H(Packed(off + k), Packed(off + l)) -= d1 * w * e[k] * e[l] / (1.0 + ee);
      }
    }
  }
  // Contacts.
  for (size_t ci = 0; ci < cts.size(); ++ci) {
    const Contact& ct = cts[ci];
    const Vec3 q = kin.position(ct.frame_slot);
    const double* a = &shared[kA * ct.index];
    const double res[3] = {s_contact_ * (yf[6] + q.x - a[0]), s_contact_ * (yf[7] + q.y - a[1]),
                           s_contact_ * (yf[8] + q.z - a[2])};
    cost += 0.5 * (res[0] * res[0] + res[1] * res[1] + res[2] * res[2]);
    if (!step) continue;
    // The residual moves with the DOF above the contact point, the root position (row k:
    // y's 6 + k) and the anchor (-s_contact).
    const double* jp = kin.jacobian(ct.frame_slot);
    const std::vector<int>& dofs = contact_dofs_[ct.index];
    const int nk = static_cast<int>(dofs.size());
    const int anchor = m_ + kA * static_cast<int>(ci);
    for (int b = 0; b < nk; ++b) {
      const int kb = dofs[b], pb = Packed(kb);
      const double jb[3] = {s_contact_ * jp[kb], s_contact_ * jp[nd_ + kb], s_contact_ * jp[2 * nd_ + kb]};
      for (int a = b; a < nk; ++a) {
        const int ka = dofs[a];
        H(Packed(ka), pb) += jb[0] * s_contact_ * jp[ka] + jb[1] * s_contact_ * jp[nd_ + ka] +
                             jb[2] * s_contact_ * jp[2 * nd_ + ka];
      }
      for (int row = 0; row < 3; ++row) {
        H(nd_ + 6 + row, pb) += jb[row] * s_contact_;
        H(anchor + row, pb) -= jb[row] * s_contact_;
        step->g(kb) += jb[row] * res[row];
      }
    }
    if (ng_ > 0) {
      // The contact point moves with the proportions too.
      double dq[3 * kMaxOffsetGroups];
      std::fill(dq, dq + 3 * ng_, 0.0);
      kin.AddOffsetGroupJacobian(ct.frame_slot, offset_groups_->groups(), ng_, dq);
      for (int g = 0; g < ng_; ++g) {
        const int pg = m_ + prop_col + g;
        for (int row = 0; row < 3; ++row) {
          const double jg_row = s_contact_ * dq[row * ng_ + g];
          step->ga(prop_col + g) += jg_row * res[row];
          H(pg, nd_ + 6 + row) += jg_row * s_contact_;
          H(pg, anchor + row) -= jg_row * s_contact_;
          for (int b = 0; b < nk; ++b)
            H(pg, Packed(dofs[b])) += jg_row * s_contact_ * jp[row * nd_ + dofs[b]];
          for (int h = 0; h <= g; ++h) H(pg, m_ + prop_col + h) += jg_row * s_contact_ * dq[row * ng_ + h];
        }
      }
    }
    for (int row = 0; row < 3; ++row) {
      const double s2 = s_contact_ * s_contact_;
      H(nd_ + 6 + row, nd_ + 6 + row) += s2;
      H(anchor + row, nd_ + 6 + row) -= s2;
      H(anchor + row, anchor + row) += s2;
      step->g(nd_ + 6 + row) += s_contact_ * res[row];
      step->ga(kA * ci + row) -= s_contact_ * res[row];
    }
  }
  return cost;
}

double ClipLmSolver::CrossTerms(const std::vector<double>& theta, const std::vector<double>& y,
                                std::vector<double>* g_theta, std::vector<double>* g_y,
                                std::vector<double>* h_theta_diag, std::vector<YyBlocks>* yy) {
  double cost = 0.0;
  // A residual of the rotations r_k and r_(k+1) alone, with its gradients j0 and j1 in them:
  // its cost, its share of the gradient and of the y-y blocks (k, k) (k+1, k+1) (k, k+1).
  auto add_pair = [&](int k, double res, const Eigen::Vector3d& j0, const Eigen::Vector3d& j1) {
    cost += 0.5 * res * res;
    if (!g_y) return;
    Eigen::Map<Eigen::Vector3d>(&(*g_y)[k * kY]) += j0 * res;
    Eigen::Map<Eigen::Vector3d>(&(*g_y)[(k + 1) * kY]) += j1 * res;
    if (!yy) return;
    (*yy)[k][0].block<3, 3>(0, 0) += j0 * j0.transpose();
    (*yy)[k + 1][0].block<3, 3>(0, 0) += j1 * j1.transpose();
    (*yy)[k][1].block<3, 3>(0, 0) += j0 * j1.transpose();
  };
  auto rotation = [&](int k) { return Vec3(y[k * kY], y[k * kY + 1], y[k * kY + 2]); };
  // The camera's tilt rate (clip_costs.h: CameraTiltRateCost), frames k and k + 1.
  if (nf_ >= 2 && s_tilt_ > 0.0) {
    std::vector<double> tilt(nf_);
    std::vector<Eigen::Vector3d> grad(nf_);
    for (int k = 0; k < nf_; ++k) {
      const Vec3 r = rotation(k);
      tilt[k] = CameraTiltRateCost::Tilt(glm::mat3_cast(QuatExp(r)), RightJacobian(-r), grad[k].data());
    }
    for (int k = 0; k + 1 < nf_; ++k)
      add_pair(k, s_tilt_ * (tilt[k + 1] - tilt[k]), -s_tilt_ * grad[k], s_tilt_ * grad[k + 1]);
  }
  // The camera's heading rate (clip_costs.h: CameraHeadingRateCost), frames k and k + 1.
  if (nf_ >= 2 && s_heading_ > 0.0) {
    std::vector<std::array<double, 2>> h(nf_);
    std::vector<std::array<double, 6>> dh(nf_);
    for (int k = 0; k < nf_; ++k) {
      const Vec3 r = rotation(k);
      CameraHeadingRateCost::Heading(glm::mat3_cast(QuatExp(r)), RightJacobian(-r), h[k].data(),
                                     dh[k].data());
    }
    for (int k = 0; k + 1 < nf_; ++k) {
      Eigen::Vector3d j0, j1;
      const double res = CameraHeadingRateCost::Residual(
          s_heading_, h[k].data(), dh[k].data(), h[k + 1].data(), dh[k + 1].data(), j0.data(), j1.data());
      add_pair(k, res, j0, j1);
    }
  }
  if (nf_ < 3) return cost;
  const double c3[3] = {1.0, -2.0, 1.0};
  // Linear second differences: theta (all DOF), gamma, root image, root position.
  auto linear = [&](const std::vector<double>& x, int stride, int offset, int dim, double scale,
                    std::vector<double>* grad, bool into_yy, std::vector<double>* diag) {
    for (int k = 1; k + 1 < nf_; ++k) {
      for (int d = 0; d < dim; ++d) {
        const size_t i0 = static_cast<size_t>(k - 1) * stride + offset + d;
        const double r = scale * (x[i0 + 2 * stride] - 2.0 * x[i0 + stride] + x[i0]);
        cost += 0.5 * r * r;
        if (grad) {
          for (int a = 0; a < 3; ++a) (*grad)[i0 + a * stride] += scale * c3[a] * r;
        }
        if (diag) {
          // A diagonal that majorises this residual's Hessian s^2 c c^T (Gershgorin: row a
          // sums to s^2 |c_a| (|1| + |-2| + |1|)), so that leaving the cross-frame blocks out
          // never makes a step overshoot: 16 s^2 in the interior instead of the exact 6 s^2.
          for (int a = 0; a < 3; ++a) (*diag)[i0 + a * stride] += 4.0 * scale * scale * std::abs(c3[a]);
        }
        if (into_yy && yy) {
          for (int a = 0; a < 3; ++a) {
            for (int b = a; b < 3; ++b)
              (*yy)[k - 1 + a][b - a](offset + d, offset + d) += scale * scale * c3[a] * c3[b];
          }
        }
      }
    }
  };
  linear(theta, nd_, 0, nd_, s_pose_, g_theta, false, h_theta_diag);
  linear(y, kY, 3, 1, s_gamma_, g_y, true, nullptr);
  linear(y, kY, 4, 2, s_image_, g_y, true, nullptr);
  if (root_free_) linear(y, kY, 6, 3, s_root_, g_y, true, nullptr);
  // The camera's angular acceleration (clip_costs.h).
  RotationSecondDifferenceCost rot(s_cam_);
  for (int k = 1; k + 1 < nf_; ++k) {
    const double* params[3] = {&y[(k - 1) * kY], &y[k * kY], &y[(k + 1) * kY]};
    double res[3], jac[3][9];
    double* jacs[3] = {jac[0], jac[1], jac[2]};
    rot.Evaluate(params, res, g_y ? jacs : nullptr);
    cost += 0.5 * (res[0] * res[0] + res[1] * res[1] + res[2] * res[2]);
    if (!g_y) continue;
    const Eigen::Vector3d rv(res[0], res[1], res[2]);
    Eigen::Matrix3d j[3];
    for (int a = 0; a < 3; ++a) j[a] = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(jac[a]);
    for (int a = 0; a < 3; ++a) {
      Eigen::Map<Eigen::Vector3d>(&(*g_y)[(k - 1 + a) * kY]) += j[a].transpose() * rv;
      if (!yy) continue;
      for (int b = a; b < 3; ++b) (*yy)[k - 1 + a][b - a].block<3, 3>(0, 0) += j[a].transpose() * j[b];
    }
  }
  return cost;
}

double ClipLmSolver::Cost(const std::vector<double>& theta, const std::vector<double>& y,
                          const std::vector<double>& shared) {
  ApplyProportions(shared);
  std::vector<double> costs(nf_, 0.0);
  FrameRanges(nf_, threads_, [&](int b, int e) {
    for (int f = b; f < e; ++f) costs[f] = FrameTerms(f, theta, y, shared, nullptr);
  });
  double c = CrossTerms(theta, y, nullptr, nullptr, nullptr, nullptr);
  for (double v : costs) c += v;
  for (int k = 0; k < nc_; ++k) {
    const double r = s_height_ * (shared[kA * k + 1] - p_.contacts[k].height);
    c += 0.5 * r * r;
  }
  for (int g = 0; g < ng_; ++g) {  // the proportions near the skeleton's
    const double r = s_prop_ * shared[prop0_ + g];
    c += 0.5 * r * r;
  }
  return c;
}

double ClipLmSolver::Assemble() {
  ApplyProportions(shared_);
  FrameRanges(nf_, threads_, [&](int b, int e) {
    for (int f = b; f < e; ++f) steps_[f].cost = FrameTerms(f, theta_, y_, shared_, &steps_[f]);
  });
  g_theta_.assign(theta_.size(), 0.0);
  g_y_.assign(y_.size(), 0.0);
  h_theta_diag_.assign(theta_.size(), 0.0);
  for (auto& b : yy_) {
    for (auto& m : b) m.setZero();
  }
  CrossTerms(theta_, y_, &g_theta_, &g_y_, &h_theta_diag_, &yy_);
  g_shared_.assign(ns_, 0.0);
  for (int f = 0; f < nf_; ++f) {
    FrameStep& s = steps_[f];
    for (int k = 0; k < nd_; ++k) {
      s.g(k) += g_theta_[static_cast<size_t>(f) * nd_ + k];
      s.hp[static_cast<size_t>(Packed(k)) * s.q + Packed(k)] +=
          h_theta_diag_[static_cast<size_t>(f) * nd_ + k];
    }
    for (int k = 0; k < kY; ++k) s.g(nd_ + k) += g_y_[static_cast<size_t>(f) * kY + k];
    for (size_t j = 0; j < shared_cols_[f].size(); ++j) g_shared_[shared_cols_[f][j]] += s.ga(j);
    for (int k = 0; k < kY; ++k) {
      if (fixed_[f * kY + k]) s.g(nd_ + k) = 0.0;
    }
  }
  // Each anchor's height near the reference's height for its point (a soft prior).
  h_shared_.assign(ns_, 0.0);
  for (int c = 0; c < nc_; ++c) {
    g_shared_[kA * c + 1] += s_height_ * s_height_ * (shared_[kA * c + 1] - p_.contacts[c].height);
    h_shared_[kA * c + 1] = s_height_ * s_height_;
  }
  for (int g = 0; g < ng_; ++g) {
    g_shared_[prop0_ + g] += s_prop_ * s_prop_ * shared_[prop0_ + g];
    h_shared_[prop0_ + g] = s_prop_ * s_prop_;
  }
  double gmax = 0.0;
  for (int f = 0; f < nf_; ++f) gmax = std::max(gmax, steps_[f].g.cwiseAbs().maxCoeff());
  const int held = HeldFocal();
  for (int c = 0; c < ns_; ++c) {
    if (c != held) gmax = std::max(gmax, std::abs(g_shared_[c]));
  }
  return gmax;
}

int ClipLmSolver::HeldFocal() const {
  if (!free_focal_ || g_shared_.size() != static_cast<size_t>(ns_)) return -1;
  const double u = shared_[ns_ - 1], g = g_shared_[ns_ - 1];
  return (u <= 0.0 && g > 0.0) || (u >= inverse_focal_max_ && g < 0.0) ? ns_ - 1 : -1;
}

}  // namespace motionrecon::internal
