#include "clip_lm.h"

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>

#include "motionrecon/clip_costs.h"
#include "motionrecon/cost_functions.h"
#include "motionrecon/status.h"
#include "parallel_for.h"

namespace motionrecon::internal {
namespace {

using Matrix = Eigen::MatrixXd;
using Vector = Eigen::VectorXd;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
constexpr int kY = 9;  // r (3), gamma, root image (2), root position (3)
constexpr int kA = 3;  // a contact's anchor (x, y, z)
constexpr double kInf = std::numeric_limits<double>::infinity();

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

// Runs fn(begin, end) over [0, n) in contiguous ranges on the process's pool: at most
// one thread per 16 frames (below that a section is too short to share).
template <typename Fn>
void FrameRanges(int n, int threads, Fn fn) {
  threads = std::max(1, std::min(threads, n / 16));
  if (threads <= 1) {
    fn(0, n);
    return;
  }
  ParallelForRanges(n, threads, fn);
}

struct Contact {
  int frame_slot;  // slot in the frame's kinematics
  int index;       // contact index (anchor kA index .. kA index + 2)
  double height;
};

// What one frame contributes to a step.
struct FrameStep {
  Matrix h;    // m x m (theta then y)
  Vector g;    // m
  Matrix e;    // m x 3 nc: couplings with the frame's contacts' anchors
  Matrix haa;  // 3 nc x 3 nc
  Vector ga;   // 3 nc
  // After elimination:
  Matrix s_yy, s_ya, s_aa;  // 9 x 9, 9 x 3nc, 3nc x 3nc
  Matrix xb, xe;            // N x 9, N x 3nc
  Eigen::LLT<Matrix> chol;  // of the theta block (damped)
  Vector dtheta_diag;       // the theta part of diag(H), for the damping and the model decrease
  double cost = 0.0;
};

class Solver {
 public:
  Solver(const ClipSolverOptions& o, const ClipProblem& p) : o_(o), p_(p) {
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
      if (dm.joint_dofs(j) > 0) blocks_.push_back({dm.joint_offset(j), dm.joint_dofs(j)});
    }
    // The columns of each feature: the DOF above its point (ascending), then r, gamma and
    // the root image.
    for (int s = 0; s < np_; ++s) {
      const JointBlocks jb = JointBlocks::Above(*skel_, p.points[s], nullptr);
      std::vector<int> cols;
      for (size_t b = 0; b < jb.offsets.size(); ++b) {
        for (int k = 0; k < jb.sizes[b]; ++k) cols.push_back(jb.offsets[b] + k);
      }
      std::sort(cols.begin(), cols.end());
      for (int k = 0; k < 6; ++k) cols.push_back(nd_ + k);
      if (cols.size() > 64) throw InvalidArgument("ClipProblem: a feature point moves with more than 58 DOF");
      columns_.push_back(std::move(cols));
    }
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
    anchors_.assign(static_cast<size_t>(kA * nc_), 0.0);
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
      anchors_[kA * c] = sx / count, anchors_[kA * c + 1] = k.height, anchors_[kA * c + 2] = sz / count;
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
  }

  ClipResult Run();

 private:
  double* th(std::vector<double>& t, int f) const { return &t[static_cast<size_t>(f) * nd_]; }

  // The frame's own terms (features, prior, contacts) at (theta, y, anchors); with `step`
  // also their gradient and IRLS Hessian. Returns 1/2 the frame's objective (inf if invalid).
  double FrameTerms(int f, const std::vector<double>& theta, const std::vector<double>& y,
                    const std::vector<double>& anchors, FrameStep* step);
  // The cross-frame terms; with `grad` their gradient (theta, y, anchors laid out as the
  // unknowns) and the diagonal of theta's part, with `yy` the y-y blocks (k, k + d).
  double CrossTerms(const std::vector<double>& theta, const std::vector<double>& y,
                    std::vector<double>* g_theta, std::vector<double>* g_y, std::vector<double>* h_theta_diag,
                    std::vector<std::array<Eigen::Matrix<double, kY, kY>, 3>>* yy);
  double Cost(const std::vector<double>& theta, const std::vector<double>& y,
              const std::vector<double>& anchors);

  const ClipSolverOptions& o_;
  const ClipProblem& p_;
  int nf_, np_, nj_, nd_, m_, nc_, threads_;
  bool root_free_ = false;  // some contact spans two frames or more
  SkeletonPtr skel_;
  std::vector<std::pair<int, int>> blocks_;
  std::vector<std::vector<int>> columns_;  // per feature point: the unknowns of a frame it moves with
  std::vector<std::vector<Contact>> contacts_;
  std::vector<std::unique_ptr<FrameKinematics>> kin_;
  double gamma_mean_, s_pose_, s_cam_, s_gamma_, s_image_, s_root_, s_contact_, s_height_, s_roll_;
  std::vector<double> h_anchor_;  // the height prior's Hessian, diagonal
  std::vector<double> theta_, y_, anchors_;
  std::vector<char> fixed_;
};

double Solver::FrameTerms(int f, const std::vector<double>& theta, const std::vector<double>& y,
                          const std::vector<double>& anchors, FrameStep* step) {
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
  const int na = kA * static_cast<int>(cts.size());
  if (step) {
    step->h.setZero(m_, m_);
    step->g.setZero(m_);
    step->e.setZero(m_, na);
    step->haa.setZero(na, na);
    step->ga.setZero(na);
  }
  double cost = 0.0;
  double jrow[2][64];
  for (int s = 0; s < np_; ++s) {
    const double w = p_.weights[static_cast<size_t>(f) * np_ + s];
    if (w <= 0.0) continue;
    const double* obs = &p_.features[(static_cast<size_t>(f) * np_ + s) * 2];
    Vec2 u;
    ProjectionJacobians pj;
    if (!ProjectWith(*rot, *jl, cam, p_.focal_length, kin.position(s), &u, step ? &pj : nullptr)) return kInf;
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
    double* h = step->h.data();  // column-major m x m; the lower triangle is filled
    for (int b = 0; b < nc; ++b) {
      const double w0 = d1 * jrow[0][b], w1 = d1 * jrow[1][b];
      double* col = h + static_cast<size_t>(cols[b]) * m_;
      for (int a = b; a < nc; ++a) col[cols[a]] += w0 * jrow[0][a] + w1 * jrow[1][a];
      step->g(cols[b]) += w0 * r0 + w1 * r1;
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
        for (int b = 0; b <= a; ++b) step->h(nd_ + a, nd_ + b) += s_roll_ * s_roll_ * grad[a] * grad[b];
      }
    }
  }
  // The prior, per joint (Huber beyond prior_robust_angle).
  const double sw = std::sqrt(o_.prior_weight);
  for (const auto& [off, n] : blocks_) {
    double s = 0.0;
    for (int k = 0; k < n; ++k) s += t[off + k] * t[off + k];
    s *= o_.prior_weight;
    double rho, d1;
    Loss(o_.prior_robust_angle > 0.0 ? RobustLoss::kHuber : RobustLoss::kNone, sw * o_.prior_robust_angle,
         1.0, s, &rho, &d1);
    cost += 0.5 * rho;
    if (!step) continue;
    for (int k = 0; k < n; ++k) {
      step->h(off + k, off + k) += d1 * o_.prior_weight;
      step->g(off + k) += d1 * o_.prior_weight * t[off + k];
    }
  }
  // Contacts.
  for (size_t ci = 0; ci < cts.size(); ++ci) {
    const Contact& ct = cts[ci];
    const Vec3 q = kin.position(ct.frame_slot);
    const double* a = &anchors[kA * ct.index];
    const double res[3] = {s_contact_ * (yf[6] + q.x - a[0]), s_contact_ * (yf[7] + q.y - a[1]),
                           s_contact_ * (yf[8] + q.z - a[2])};
    cost += 0.5 * (res[0] * res[0] + res[1] * res[1] + res[2] * res[2]);
    if (!step) continue;
    const double* jp = kin.jacobian(ct.frame_slot);
    Eigen::Matrix<double, 3, Eigen::Dynamic> jc = Eigen::Matrix<double, 3, Eigen::Dynamic>::Zero(3, m_);
    for (int row = 0; row < 3; ++row) {
      for (int k = 0; k < nd_; ++k) jc(row, k) = s_contact_ * jp[row * nd_ + k];
      jc(row, nd_ + 6 + row) = s_contact_;
    }
    const Eigen::Matrix3d ja = -s_contact_ * Eigen::Matrix3d::Identity();
    const Eigen::Vector3d rv(res[0], res[1], res[2]);
    step->h.selfadjointView<Eigen::Lower>().rankUpdate(jc.transpose(), 1.0);
    step->g.noalias() += jc.transpose() * rv;
    step->e.middleCols(kA * ci, kA).noalias() += jc.transpose() * ja;
    step->haa.block(kA * ci, kA * ci, kA, kA).noalias() += ja.transpose() * ja;
    step->ga.segment(kA * ci, kA).noalias() += ja.transpose() * rv;
  }
  if (step) step->h.triangularView<Eigen::StrictlyUpper>() = step->h.transpose();
  return cost;
}

double Solver::CrossTerms(const std::vector<double>& theta, const std::vector<double>& y,
                          std::vector<double>* g_theta, std::vector<double>* g_y,
                          std::vector<double>* h_theta_diag,
                          std::vector<std::array<Eigen::Matrix<double, kY, kY>, 3>>* yy) {
  if (nf_ < 3) return 0.0;
  double cost = 0.0;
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

double Solver::Cost(const std::vector<double>& theta, const std::vector<double>& y,
                    const std::vector<double>& anchors) {
  std::vector<double> costs(nf_, 0.0);
  FrameRanges(nf_, threads_, [&](int b, int e) {
    for (int f = b; f < e; ++f) costs[f] = FrameTerms(f, theta, y, anchors, nullptr);
  });
  double c = CrossTerms(theta, y, nullptr, nullptr, nullptr, nullptr);
  for (double v : costs) c += v;
  for (int k = 0; k < nc_; ++k) {
    const double r = s_height_ * (anchors[kA * k + 1] - p_.contacts[k].height);
    c += 0.5 * r * r;
  }
  return c;
}

ClipResult Solver::Run() {
  const auto start = std::chrono::steady_clock::now();
  ClipResult out;
  std::vector<FrameStep> steps(nf_);
  const int nred = nf_ * kY + kA * nc_;
  Eigen::SimplicialLLT<Eigen::SparseMatrix<double>> llt;
  bool analysed = false;
  double cost = Cost(theta_, y_, anchors_);
  if (!std::isfinite(cost))
    throw InvalidArgument("the whole-clip solve cannot start: a feature point is behind its camera");
  out.initial_cost = cost;
  double lambda = 1e-4, nu = 2.0;
  int iterations = 0, successful = 0;
  std::string why = "iteration limit";
  std::vector<double> g_theta, g_y, h_theta_diag, g_a;
  std::vector<std::array<Eigen::Matrix<double, kY, kY>, 3>> yy(nf_);
  bool need_assembly = true;
  for (; iterations < o_.max_iterations; ++iterations) {
    if (need_assembly) {
      FrameRanges(nf_, threads_, [&](int b, int e) {
        for (int f = b; f < e; ++f) steps[f].cost = FrameTerms(f, theta_, y_, anchors_, &steps[f]);
      });
      g_theta.assign(theta_.size(), 0.0);
      g_y.assign(y_.size(), 0.0);
      h_theta_diag.assign(theta_.size(), 0.0);
      for (auto& b : yy) {
        for (auto& m : b) m.setZero();
      }
      CrossTerms(theta_, y_, &g_theta, &g_y, &h_theta_diag, &yy);
      g_a.assign(kA * nc_, 0.0);
      for (int f = 0; f < nf_; ++f) {
        FrameStep& s = steps[f];
        for (int k = 0; k < nd_; ++k) {
          s.g(k) += g_theta[static_cast<size_t>(f) * nd_ + k];
          s.h(k, k) += h_theta_diag[static_cast<size_t>(f) * nd_ + k];
        }
        for (int k = 0; k < kY; ++k) s.g(nd_ + k) += g_y[static_cast<size_t>(f) * kY + k];
        for (size_t ci = 0; ci < contacts_[f].size(); ++ci) {
          const int c = contacts_[f][ci].index;
          for (int q = 0; q < kA; ++q) g_a[kA * c + q] += s.ga(kA * ci + q);
        }
        for (int k = 0; k < kY; ++k) {
          if (fixed_[f * kY + k]) s.g(nd_ + k) = 0.0;
        }
      }
      // Each anchor's height near the reference's height for its point (a soft prior).
      h_anchor_.assign(kA * nc_, 0.0);
      for (int c = 0; c < nc_; ++c) {
        g_a[kA * c + 1] += s_height_ * s_height_ * (anchors_[kA * c + 1] - p_.contacts[c].height);
        h_anchor_[kA * c + 1] = s_height_ * s_height_;
      }
      double gmax = 0.0;
      for (int f = 0; f < nf_; ++f) gmax = std::max(gmax, steps[f].g.cwiseAbs().maxCoeff());
      for (double v : g_a) gmax = std::max(gmax, std::abs(v));
      if (gmax < 1e-10) {
        why = "gradient tolerance";
        out.converged = true;
        break;
      }
      need_assembly = false;
    }
    // Damping: lambda diag(H), the diagonal clamped to [1e-6, 1e32] (Ceres' rule).
    auto damp = [&](double d) { return lambda * std::clamp(d, 1e-6, 1e32); };
    std::vector<double> d_y(y_.size()), d_a(kA * nc_, 0.0);
    for (int f = 0; f < nf_; ++f) {
      for (int k = 0; k < kY; ++k) d_y[f * kY + k] = steps[f].h(nd_ + k, nd_ + k) + yy[f][0](k, k);
    }
    for (int f = 0; f < nf_; ++f) {
      for (size_t ci = 0; ci < contacts_[f].size(); ++ci) {
        const int c = contacts_[f][ci].index;
        for (int q = 0; q < kA; ++q) d_a[kA * c + q] += steps[f].haa(kA * ci + q, kA * ci + q);
      }
    }
    // Eliminate theta per frame: the factors of M, the step's matrix with theta's
    // smoothness majorised by a diagonal.
    std::atomic<bool> ok{true};
    FrameRanges(nf_, threads_, [&](int b, int e) {
      for (int f = b; f < e; ++f) {
        FrameStep& s = steps[f];
        Matrix a = s.h.topLeftCorner(nd_, nd_);
        s.dtheta_diag = a.diagonal().unaryExpr(damp);
        a.diagonal() += s.dtheta_diag;
        s.chol.compute(a);
        if (s.chol.info() != Eigen::Success) {
          ok = false;
          continue;
        }
        const auto bm = s.h.topRightCorner(nd_, kY);
        s.xb = s.chol.solve(Matrix(bm));
        s.s_yy = s.h.bottomRightCorner(kY, kY) - bm.transpose() * s.xb;
        // A frame without contacts has no anchor columns: Eigen must not take blocks of, or
        // solve for, an empty matrix (its data pointer is null).
        if (s.e.cols() > 0) {
          s.xe = s.chol.solve(Matrix(s.e.topRows(nd_)));
          s.s_ya = s.e.bottomRows(kY) - bm.transpose() * s.xe;
          s.s_aa = s.haa - s.e.topRows(nd_).transpose() * s.xe;
        } else {
          s.xe.resize(nd_, 0);
          s.s_ya.resize(kY, 0);
          s.s_aa.resize(0, 0);
        }
      }
    });
    if (!ok) {
      lambda *= nu, nu *= 2.0;
      continue;
    }
    // The reduced matrix in y and the anchors.
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(static_cast<size_t>(nf_) * kY * kY * 3 + 64);
    auto add = [&](int i, int j, double v) {
      if (i >= j) trip.emplace_back(i, j, v);  // lower triangle
    };
    for (int f = 0; f < nf_; ++f) {
      const FrameStep& s = steps[f];
      for (int d = 0; d < 3 && f + d < nf_; ++d) {
        for (int a = 0; a < kY; ++a) {
          for (int b = 0; b < kY; ++b) {
            double v = yy[f][d](a, b);
            if (d == 0) v += s.s_yy(a, b);
            const int ia = f * kY + a, ib = (f + d) * kY + b;
            if (fixed_[ia] || fixed_[ib]) continue;
            // The pattern is analysed once, so every entry that can ever be nonzero goes in,
            // zeros too (a block that is zero at the start — cameras turned about one axis —
            // fills in later): a frame's own block is dense; between frames only the camera
            // rotations couple with each other, the other unknowns each with itself.
            if (d > 0 && !(a < 3 && b < 3) && a != b) continue;
            add(ib, ia, v);  // H((f + d, b), (f, a)): the lower half
          }
        }
      }
      for (int a = 0; a < kY; ++a) {
        const int ia = f * kY + a;
        add(ia, ia, fixed_[ia] ? 1.0 : damp(d_y[ia]));
      }
      for (size_t ci = 0; ci < contacts_[f].size(); ++ci) {
        const int c = contacts_[f][ci].index;
        for (int q = 0; q < kA; ++q) {
          const int iq = nf_ * kY + kA * c + q;
          for (int a = 0; a < kY; ++a) {
            if (!fixed_[f * kY + a]) add(iq, f * kY + a, s.s_ya(a, kA * ci + q));
          }
          for (size_t cj = 0; cj < contacts_[f].size(); ++cj) {
            const int c2 = contacts_[f][cj].index;
            for (int q2 = 0; q2 < kA; ++q2)
              add(iq, nf_ * kY + kA * c2 + q2, s.s_aa(kA * ci + q, kA * cj + q2));
          }
        }
      }
    }
    for (int c = 0; c < kA * nc_; ++c) add(nf_ * kY + c, nf_ * kY + c, h_anchor_[c] + damp(d_a[c]));
    Eigen::SparseMatrix<double> sm(nred, nred);
    sm.setFromTriplets(trip.begin(), trip.end());
    if (!analysed) {
      llt.analyzePattern(sm);
      analysed = true;
    }
    llt.factorize(sm);
    if (llt.info() != Eigen::Success) {
      lambda *= nu, nu *= 2.0;
      continue;
    }
    // Unknowns laid out flat: theta (F N), y (F 9), anchors (2 C).
    const size_t n_theta = static_cast<size_t>(nf_) * nd_, n_y = static_cast<size_t>(nf_) * kY;
    const size_t n_all = n_theta + n_y + kA * nc_;
    std::vector<double> lam(n_all);  // the damping, diagonal
    for (int f = 0; f < nf_; ++f) {
      for (int k = 0; k < nd_; ++k) lam[static_cast<size_t>(f) * nd_ + k] = steps[f].dtheta_diag(k);
      for (int k = 0; k < kY; ++k)
        lam[n_theta + f * kY + k] = fixed_[f * kY + k] ? 0.0 : damp(d_y[f * kY + k]);
    }
    for (int c = 0; c < kA * nc_; ++c) lam[n_theta + n_y + c] = damp(d_a[c]);
    // z = M^-1 b by the elimination (frames in parallel on long clips).
    const int pcg_threads = nf_ >= 256 ? threads_ : 1;
    std::vector<Vector> xg(nf_), ra(nf_), oa(nf_);
    Vector rhs(nred);
    auto apply_m_inverse = [&](const Vector& bvec, Vector* z) {
      z->setZero(n_all);
      rhs.setZero();
      rhs.tail(kA * nc_) = bvec.tail(kA * nc_);
      FrameRanges(nf_, pcg_threads, [&](int b0, int e0) {
        for (int f = b0; f < e0; ++f) {
          const FrameStep& s = steps[f];
          xg[f] = s.chol.solve(bvec.segment(static_cast<size_t>(f) * nd_, nd_));
          const Vector ry =
              bvec.segment(n_theta + f * kY, kY) - s.h.topRightCorner(nd_, kY).transpose() * xg[f];
          for (int k = 0; k < kY; ++k) rhs(f * kY + k) = fixed_[f * kY + k] ? 0.0 : ry(k);
          if (!contacts_[f].empty()) ra[f] = s.e.topRows(nd_).transpose() * xg[f];
        }
      });
      for (int f = 0; f < nf_; ++f) {
        for (size_t ci = 0; ci < contacts_[f].size(); ++ci) {
          const int c = contacts_[f][ci].index;
          for (int q = 0; q < kA; ++q) rhs(nf_ * kY + kA * c + q) -= ra[f](kA * ci + q);
        }
      }
      const Vector zr = llt.solve(rhs);
      z->segment(n_theta, n_y + kA * nc_) = zr;
      FrameRanges(nf_, pcg_threads, [&](int b0, int e0) {
        for (int f = b0; f < e0; ++f) {
          const FrameStep& s = steps[f];
          const int nct = static_cast<int>(contacts_[f].size());
          Eigen::Matrix<double, kY, 1> dy = zr.segment<kY>(f * kY);
          for (int k = 0; k < kY; ++k) {
            if (fixed_[f * kY + k]) dy(k) = 0.0, (*z)(n_theta + f * kY + k) = 0.0;
          }
          auto dt = z->segment(static_cast<size_t>(f) * nd_, nd_);
          dt = xg[f];
          dt.noalias() -= s.xb * dy;
          for (int ci = 0; ci < nct; ++ci) {
            for (int q = 0; q < kA; ++q)
              dt.noalias() -= s.xe.col(kA * ci + q) * zr(nf_ * kY + kA * contacts_[f][ci].index + q);
          }
        }
      });
    };
    // out = (H + damping) v with theta's smoothness exact (for the conjugate gradients).
    const double s2 = s_pose_ * s_pose_;
    auto apply_k = [&](const Vector& v, Vector* out) {
      out->setZero(n_all);
      FrameRanges(nf_, pcg_threads, [&](int b0, int e0) {
        Vector vf(m_), of(m_);
        for (int f = b0; f < e0; ++f) {
          const FrameStep& s = steps[f];
          vf.head(nd_) = v.segment(static_cast<size_t>(f) * nd_, nd_);
          vf.tail(kY) = v.segment(n_theta + f * kY, kY);
          const int nct = static_cast<int>(contacts_[f].size());
          Vector va(kA * nct);
          for (int ci = 0; ci < nct; ++ci) {
            for (int q = 0; q < kA; ++q) va(kA * ci + q) = v(n_theta + n_y + kA * contacts_[f][ci].index + q);
          }
          of.noalias() = s.h * vf;
          if (nct) of.noalias() += s.e * va;
          auto ot = out->segment(static_cast<size_t>(f) * nd_, nd_);
          ot = of.head(nd_) - Eigen::Map<const Vector>(&h_theta_diag[static_cast<size_t>(f) * nd_], nd_)
                                  .cwiseProduct(vf.head(nd_));  // the majoriser out, the exact term in
          // theta's smoothness, gathered: out_k = s^2 sum_j c_(k - j + 1) r_j over the interior j
          // next to k, with r_j = v_(j+1) - 2 v_j + v_(j-1).
          for (int j = std::max(1, f - 1); j <= std::min(nf_ - 2, f + 1); ++j) {
            const double c = (j == f) ? -2.0 : 1.0;
            ot += (s2 * c) * (v.segment(static_cast<size_t>(j + 1) * nd_, nd_) -
                              2.0 * v.segment(static_cast<size_t>(j) * nd_, nd_) +
                              v.segment(static_cast<size_t>(j - 1) * nd_, nd_));
          }
          auto oy = out->segment(n_theta + f * kY, kY);
          oy = of.tail(kY);
          for (int d = 0; d < 3; ++d) {
            if (f + d < nf_) oy += yy[f][d] * v.segment(n_theta + (f + d) * kY, kY);
            if (d > 0 && f - d >= 0) oy += yy[f - d][d].transpose() * v.segment(n_theta + (f - d) * kY, kY);
          }
          if (nct) oa[f] = s.e.transpose() * vf + s.haa * va;
        }
      });
      for (int f = 0; f < nf_; ++f) {
        for (size_t ci = 0; ci < contacts_[f].size(); ++ci) {
          for (int q = 0; q < kA; ++q)
            (*out)(n_theta + n_y + kA * contacts_[f][ci].index + q) += oa[f](kA * ci + q);
        }
      }
      for (size_t i = 0; i < n_all; ++i) (*out)(i) += lam[i] * v(i);
      for (int c = 0; c < kA * nc_; ++c) (*out)(n_theta + n_y + c) += h_anchor_[c] * v(n_theta + n_y + c);
      for (size_t i = n_theta; i < n_theta + n_y; ++i) {
        if (fixed_[i - n_theta]) (*out)(i) = v(i);
      }
    };
    Vector bvec(n_all);
    for (int f = 0; f < nf_; ++f) {
      bvec.segment(static_cast<size_t>(f) * nd_, nd_) = -steps[f].g.head(nd_);
      bvec.segment(n_theta + f * kY, kY) = -steps[f].g.tail(kY);
    }
    for (int c = 0; c < kA * nc_; ++c) bvec(n_theta + n_y + c) = -g_a[c];
    // Preconditioned conjugate gradients on K d = -g, started from M^-1 (-g).
    Vector delta, r(n_all), z, pdir, kp;
    apply_m_inverse(bvec, &delta);
    if (s_pose_ > 0.0 && nf_ >= 3 && o_.linear_iterations > 0) {
      apply_k(delta, &kp);
      r = bvec - kp;
      apply_m_inverse(r, &z);
      pdir = z;
      double rz = r.dot(z);
      const double tol = o_.linear_tolerance * bvec.norm();
      for (int it = 0; it < o_.linear_iterations && r.norm() > tol; ++it) {
        apply_k(pdir, &kp);
        const double pk = pdir.dot(kp);
        if (!(pk > 0.0)) break;
        const double alpha = rz / pk;
        delta += alpha * pdir;
        r -= alpha * kp;
        apply_m_inverse(r, &z);
        const double rz2 = r.dot(z);
        pdir = z + (rz2 / rz) * pdir;
        rz = rz2;
      }
    }
    // The model's decrease: -g.d - 1/2 d.(K - damping).d.
    apply_k(delta, &kp);
    double model = 0.0;
    for (size_t i = 0; i < n_all; ++i)
      model += bvec(i) * delta(i) - 0.5 * delta(i) * (kp(i) - lam[i] * delta(i));
    std::vector<double> theta2 = theta_, y2 = y_, anchors2 = anchors_;
    for (size_t i = 0; i < n_theta; ++i) theta2[i] += delta(i);
    for (size_t i = 0; i < n_y; ++i) y2[i] += fixed_[i] ? 0.0 : delta(n_theta + i);
    for (int c = 0; c < kA * nc_; ++c) anchors2[c] += delta(n_theta + n_y + c);
    const double cost2 = Cost(theta2, y2, anchors2);
    const double change = cost - cost2;
    if (std::isfinite(cost2) && change > 0.0) {
      const double rho = model > 0.0 ? change / model : 1.0;
      theta_.swap(theta2), y_.swap(y2), anchors_.swap(anchors2);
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
    for (int q = 0; q < kA; ++q) out.anchors[3 * c + q] = anchors_[kA * c + q];
  }
  // Eq. 13 per frame (unweighted, no loss).
  out.errors.assign(nf_, 0.0);
  for (int f = 0; f < nf_; ++f) {
    kin_[f]->Update(&theta_[static_cast<size_t>(f) * nd_]);
    const Camera& c = out.cameras[f];
    for (int s = 0; s < np_; ++s) {
      if (p_.weights[static_cast<size_t>(f) * np_ + s] <= 0.0) continue;
      const double* obs = &p_.features[(static_cast<size_t>(f) * np_ + s) * 2];
      Vec2 u;
      if (!Project(c, p_.focal_length, kin_[f]->position(s), &u)) {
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

}  // namespace

ClipResult SolveClipStructured(const ClipSolverOptions& options, const ClipProblem& problem) {
  Solver s(options, problem);
  return s.Run();
}

}  // namespace motionrecon::internal
