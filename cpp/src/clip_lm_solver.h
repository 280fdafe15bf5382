// Private: the state and the pieces of the structured Levenberg-Marquardt of
// the whole-clip solve (clip_lm.h describes the method). Its work is in three
// files: the set-up and the iterations (clip_lm.cc), the objective's terms and
// their assembly into per-frame blocks (clip_lm_terms.cc), and the step from
// those blocks: theta eliminated per frame, the reduced system in the y's and
// shared unknowns (anchors, log scales, 1/f), conjugate gradients on the exact step equations
// (clip_lm_step.cc).
#pragma once

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <array>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "cost_functions.h"
#include "motionrecon/clip_solver.h"
#include "parallel_for.h"

namespace motionrecon::internal {

class ClipLmSolver {
 public:
  ClipLmSolver(const ClipSolverOptions& o, const ClipProblem& p);

  ClipResult Run();

  // For the tests: the unknowns where the solve starts (theta F x N, then y F x 9, then the
  // shared ones), and 1/2 the objective at x with its gradient (0 for the fixed y's).
  std::vector<double> Unknowns() const;
  double CostAndGradient(const std::vector<double>& x, std::vector<double>* gradient);

 private:
  using Matrix = Eigen::MatrixXd;
  using Vector = Eigen::VectorXd;
  static constexpr int kY = 9;  // r (3), gamma, root image (2), root position (3)
  static constexpr int kA = 3;  // a contact's anchor (x, y, z)
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  // The y-y blocks of the cross-frame terms: frame k with frames k, k + 1, k + 2.
  using YyBlocks = std::array<Eigen::Matrix<double, kY, kY>, 3>;

  struct Contact {
    int frame_slot;  // slot in the frame's kinematics
    int index;       // contact index (anchor kA index .. kA index + 2)
    double height;
  };

  // What one frame contributes to a step. Its unknowns: theta then y (m), and its shared
  // unknowns (shared_cols_: its contacts' anchors, 3 each, the proportions' log scales, then
  // 1/f when the focal length is free; na of them). The Hessian is kept in the elimination's order (Packed():
  // theta reversed, children before parents, so that a limb's DOF couple only with their own limb, the trunk
  // and what follows; then y; then the shared unknowns; q = m + na), as the lower triangle of a row-major q x
  // q matrix, whose envelope (envelope_cholesky.h) stays small.
  struct FrameStep {
    int q = 0;
    std::vector<double> hp;  // q x q, undamped (theta's smoothness as its majorising diagonal)
    Vector g;                // m, in the unknowns' order
    Vector ga;               // na
    // After elimination:
    Matrix s_yy, s_ya, s_aa;  // 9 x 9, 9 x na, na x na
    // hp damped and factorised over theta: L of the theta block, and in the rows past it
    // W^T = (L^-1 [B E])^T, B and E theta's couplings with y and the shared unknowns.
    std::vector<double> factor;  // q x q
    std::vector<int> env;        // q: each row's envelope (hp's and the factor's)
    Vector dtheta_diag;          // the theta part of the damping, for the model decrease
    double cost = 0.0;
  };

  // Runs fn(begin, end) over [0, n) in contiguous ranges on the process's pool: at most
  // one thread per 16 frames (below that a section is too short to share), chunks of 4
  // frames or more claimed in turn (ParallelForChunks: on 2 threads, one range each had the
  // caller wait ~10% of a 51-frame solve for its helper). Every frame's result is its own:
  // the split changes nothing.
  template <typename Fn>
  static void FrameRanges(int n, int threads, Fn fn) {
    threads = std::max(1, std::min(threads, n / 16));
    if (threads <= 1) {
      fn(0, n);
      return;
    }
    ParallelForChunks(n, threads, 4, fn);
  }

  // The elimination's order of unknown i of a frame (theta then y).
  int Packed(int i) const { return i < nd_ ? nd_ - 1 - i : i; }

  // --- the objective (clip_lm_terms.cc)
  // The frame's own terms (features, prior, contacts) at (theta, y, shared); with `step`
  // also their gradient and IRLS Hessian. Returns 1/2 the frame's objective (inf if invalid).
  double FrameTerms(int f, const std::vector<double>& theta, const std::vector<double>& y,
                    const std::vector<double>& shared, FrameStep* step);
  // The cross-frame terms; with `grad` their gradient (theta, y laid out as the
  // unknowns) and the diagonal of theta's part, with `yy` the y-y blocks (k, k + d).
  double CrossTerms(const std::vector<double>& theta, const std::vector<double>& y,
                    std::vector<double>* g_theta, std::vector<double>* g_y, std::vector<double>* h_theta_diag,
                    std::vector<YyBlocks>* yy);
  double Cost(const std::vector<double>& theta, const std::vector<double>& y,
              const std::vector<double>& shared);
  // Brings every frame's kinematics to the proportions (log scales) in `shared`; serial, a
  // no-op when they are the ones the kinematics hold.
  void ApplyProportions(const std::vector<double>& shared);
  // Every term's gradient and (IRLS, theta's smoothness majorised) Hessian at the current
  // unknowns, gathered per frame into steps_, with the shared unknowns' gradient g_shared_,
  // the cross-frame y-y blocks yy_ and the height prior h_shared_. Returns max |gradient|.
  double Assemble();

  // --- the step (clip_lm_step.cc), from what Assemble gathered
  // The Levenberg-Marquardt step at damping lambda and its model decrease; false when a
  // factorisation fails (the caller damps more).
  bool Step(double lambda, Vector* delta, double* model);
  // The shared index of 1/f when it sits on a bound of its range and the gradient pushes it
  // out (the step then holds it, and the convergence test leaves its gradient out); else -1.
  int HeldFocal() const;
  // theta eliminated per frame: the damped Cholesky factor of each frame's theta block and
  // the Schur complements in y and the shared unknowns.
  bool Eliminate(double lambda);
  // The reduced matrix in the y's and the shared unknowns, factorised (sparse Cholesky).
  bool FactorReduced(double lambda, const std::vector<double>& d_y, const std::vector<double>& d_s);
  // z = M^-1 bvec by the elimination (frames in parallel).
  void ApplyMInverse(const Vector& bvec, Vector* z);
  // out = (H + damping) v with theta's smoothness exact (for the conjugate gradients).
  void ApplyK(const Vector& v, Vector* out);

  const ClipSolverOptions& o_;
  const ClipProblem& p_;
  int nf_, np_, nj_, nd_, m_, nc_, threads_;
  int ns_;      // shared unknowns: 3 per contact (anchors), the proportions, then 1/f when free
  int ng_ = 0;  // offset groups: their log scales are shared unknowns prop0_ .. prop0_ + ng_ - 1
  int prop0_ = 0;
  std::unique_ptr<OffsetGroups> offset_groups_;  // with groups: the groups, their scaled skeletons
  bool free_focal_ = false;                      // 1/f is the last shared unknown, in [0, inverse_focal_max_]
  double inverse_focal_max_ = 0.0;
  int held_ = -1;           // HeldFocal() for the step being taken
  bool root_free_ = false;  // some contact spans two frames or more
  SkeletonPtr skel_;
  std::vector<std::pair<int, int>> blocks_;
  std::vector<int> block_joints_;          // the joint of each block
  std::vector<std::vector<int>> columns_;  // per feature point: the unknowns of a frame it moves with
  std::vector<std::vector<Contact>> contacts_;
  std::vector<std::vector<int>> contact_dofs_;  // per contact: the DOF above its point, ascending
  std::vector<std::vector<int>> shared_cols_;   // per frame: its shared unknowns (hp's rows past m)
  std::vector<std::unique_ptr<FrameKinematics>> kin_;
  double gamma_mean_, s_pose_, s_cam_, s_gamma_, s_image_, s_root_, s_contact_, s_height_, s_roll_, s_tilt_,
      s_heading_;
  double s_prop_ = 0.0;
  std::vector<double> h_shared_;  // the height prior's Hessian, diagonal
  std::vector<double> theta_, y_, shared_;
  std::vector<char> fixed_;
  size_t n_theta_, n_y_, n_all_;  // the unknowns laid out flat: theta (F N), y (F 9), shared (ns_)
  // Assembled at the current unknowns (Assemble):
  std::vector<FrameStep> steps_;
  std::vector<double> g_theta_, g_y_, h_theta_diag_, g_shared_;
  std::vector<YyBlocks> yy_;
  // The step's (Step):
  Eigen::SimplicialLLT<Eigen::SparseMatrix<double>> llt_;
  bool analysed_ = false;                // llt_'s pattern (the same in every step)
  Eigen::SparseMatrix<double> reduced_;  // the reduced matrix (lower triangle), its pattern fixed
  std::vector<int> slots_;               // where each entry FactorReduced emits lands in reduced_
  std::vector<double> lam_;              // the damping, diagonal, over all unknowns
  std::vector<Vector> xg_, ra_, oa_;     // per frame scratch of ApplyMInverse and ApplyK
  Vector rhs_;
};

}  // namespace motionrecon::internal
