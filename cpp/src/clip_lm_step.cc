// The step of the structured Levenberg-Marquardt (clip_lm.h): theta eliminated
// frame by frame, the reduced system in the y's and the shared unknowns (a sparse
// Cholesky), and conjugate gradients on the exact step equations with that
// elimination as the preconditioner.
#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <atomic>
#include <vector>

#include "clip_lm_solver.h"
#include "envelope_cholesky.h"

namespace motionrecon::internal {
namespace {

// Damping: lambda diag(H), the diagonal clamped to [1e-6, 1e32] (Ceres' rule).
double Damp(double lambda, double d) { return lambda * std::clamp(d, 1e-6, 1e32); }

}  // namespace

bool ClipLmSolver::Eliminate(double lambda) {
  // Eliminate theta per frame: the factors of M, the step's matrix with theta's
  // smoothness majorised by a diagonal. Theta is reversed (children before parents: the DOF
  // map numbers joints parents first), so that a limb's DOF couple only with their own limb,
  // the trunk and what follows, and the factorisation stays in the envelope.
  std::atomic<bool> ok{true};
  FrameRanges(nf_, threads_, [&](int b, int e) {
    for (int f = b; f < e; ++f) {
      FrameStep& s = steps_[f];
      const int q = s.q, na = q - m_;
      s.factor = s.hp;
      s.dtheta_diag.resize(nd_);
      double* a = s.factor.data();
      for (int k = 0; k < nd_; ++k) {
        double& d = a[static_cast<size_t>(Packed(k)) * q + Packed(k)];
        s.dtheta_diag(k) = Damp(lambda, d);
        d += s.dtheta_diag(k);
      }
      s.env.resize(q);
      FindEnvelope(a, q, s.env.data());
      if (!PartialEnvelopeCholesky(a, q, nd_, s.env.data())) {
        ok = false;
        continue;
      }
      // The Schur complements, from the trailing block (lower triangle).
      auto at = [&](int r, int c) {
        return r >= c ? a[static_cast<size_t>(r) * q + c] : a[static_cast<size_t>(c) * q + r];
      };
      s.s_yy.resize(kY, kY);
      for (int i = 0; i < kY; ++i) {
        for (int j = 0; j < kY; ++j) s.s_yy(i, j) = at(nd_ + i, nd_ + j);
      }
      s.s_ya.resize(kY, na);
      s.s_aa.resize(na, na);
      for (int i = 0; i < na; ++i) {
        for (int j = 0; j < kY; ++j) s.s_ya(j, i) = at(m_ + i, nd_ + j);
        for (int j = 0; j < na; ++j) s.s_aa(i, j) = at(m_ + i, m_ + j);
      }
    }
  });
  return ok;
}

bool ClipLmSolver::FactorReduced(double lambda, const std::vector<double>& d_y,
                                 const std::vector<double>& d_s) {
  const int nred = nf_ * kY + ns_;
  // The entries are emitted in the same order at every step. The first step gathers them
  // (triplets, duplicates summed) and finds where each lands in the matrix; later steps
  // add them there directly.
  const bool first = !analysed_;
  std::vector<Eigen::Triplet<double>> trip;
  if (first) {
    trip.reserve(static_cast<size_t>(nf_) * kY * kY * 3 + 64);
  } else {
    std::fill(reduced_.valuePtr(), reduced_.valuePtr() + reduced_.nonZeros(), 0.0);
  }
  double* values = first ? nullptr : reduced_.valuePtr();
  size_t next = 0;
  auto emit = [&](int i, int j, double v) {
    if (first) {
      trip.emplace_back(i, j, v);
    } else {
      values[slots_[next++]] += v;
    }
  };
  // A held shared unknown (HeldFocal) keeps its entries in the pattern, as zeros, and a unit
  // diagonal: its step is 0.
  const int held_row = held_ >= 0 ? nf_ * kY + held_ : -1;
  auto add = [&](int i, int j, double v) {
    if (i == held_row || j == held_row) v = 0.0;
    if (i >= j) emit(i, j, v);  // lower triangle
  };
  for (int f = 0; f < nf_; ++f) {
    const FrameStep& s = steps_[f];
    for (int d = 0; d < 3 && f + d < nf_; ++d) {
      for (int a = 0; a < kY; ++a) {
        for (int b = 0; b < kY; ++b) {
          double v = yy_[f][d](a, b);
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
      add(ia, ia, fixed_[ia] ? 1.0 : Damp(lambda, d_y[ia]));
    }
    const std::vector<int>& sc = shared_cols_[f];
    for (size_t i = 0; i < sc.size(); ++i) {
      const int iq = nf_ * kY + sc[i];
      for (int a = 0; a < kY; ++a) {
        if (!fixed_[f * kY + a]) add(iq, f * kY + a, s.s_ya(a, i));
      }
      for (size_t j = 0; j < sc.size(); ++j) add(iq, nf_ * kY + sc[j], s.s_aa(i, j));
    }
  }
  for (int c = 0; c < ns_; ++c) {
    const int i = nf_ * kY + c;
    if (c == held_) {
      emit(i, i, 1.0);
    } else {
      add(i, i, h_shared_[c] + Damp(lambda, d_s[c]));
    }
  }
  if (first) {
    reduced_.resize(nred, nred);
    reduced_.setFromTriplets(trip.begin(), trip.end());
    reduced_.makeCompressed();
    slots_.resize(trip.size());
    const int* outer = reduced_.outerIndexPtr();
    const int* inner = reduced_.innerIndexPtr();
    for (size_t t = 0; t < trip.size(); ++t) {  // column-major: column j's rows, ascending
      const int j = trip[t].col(), i = trip[t].row();
      slots_[t] = static_cast<int>(std::lower_bound(inner + outer[j], inner + outer[j + 1], i) - inner);
    }
    llt_.analyzePattern(reduced_);
    analysed_ = true;
  }
  llt_.factorize(reduced_);
  return llt_.info() == Eigen::Success;
}

void ClipLmSolver::ApplyMInverse(const Vector& bvec, Vector* z) {
  // With M's theta block L L^T and W = L^-1 [B E] (Eliminate): u = L^-1 b_theta, the reduced
  // right-hand side b_(y, shared) - W^T u, and theta's part L^-T (u - W d_(y, shared)).
  z->setZero(n_all_);
  rhs_.setZero();
  rhs_.tail(ns_) = bvec.tail(ns_);
  FrameRanges(nf_, threads_, [&](int b0, int e0) {
    for (int f = b0; f < e0; ++f) {
      const FrameStep& s = steps_[f];
      const int q = s.q;
      const double* l = s.factor.data();
      Vector& uf = xg_[f];
      uf.resize(nd_);
      for (int k = 0; k < nd_; ++k) uf(nd_ - 1 - k) = bvec(static_cast<size_t>(f) * nd_ + k);
      EnvelopeForward(l, q, nd_, s.env.data(), uf.data());
      for (int k = 0; k < kY; ++k) {
        const double ry =
            bvec(n_theta_ + f * kY + k) - EnvelopeRowDot(l, q, nd_ + k, nd_, s.env.data(), uf.data());
        rhs_(f * kY + k) = fixed_[f * kY + k] ? 0.0 : ry;
      }
      const int na = q - m_;
      ra_[f].resize(na);
      for (int j = 0; j < na; ++j) ra_[f](j) = EnvelopeRowDot(l, q, m_ + j, nd_, s.env.data(), uf.data());
    }
  });
  for (int f = 0; f < nf_; ++f) {
    for (size_t j = 0; j < shared_cols_[f].size(); ++j) rhs_(nf_ * kY + shared_cols_[f][j]) -= ra_[f](j);
  }
  if (held_ >= 0) rhs_(nf_ * kY + held_) = 0.0;
  const Vector zr = llt_.solve(rhs_);
  z->segment(n_theta_, n_y_ + ns_) = zr;
  FrameRanges(nf_, threads_, [&](int b0, int e0) {
    for (int f = b0; f < e0; ++f) {
      const FrameStep& s = steps_[f];
      const int q = s.q;
      const double* l = s.factor.data();
      const std::vector<int>& sc = shared_cols_[f];
      Vector& v = xg_[f];  // u, then u - W d, then theta's step (reversed)
      for (int k = 0; k < kY; ++k) {
        if (fixed_[f * kY + k]) {
          (*z)(n_theta_ + f * kY + k) = 0.0;
        } else {
          EnvelopeRowAxpy(l, q, nd_ + k, nd_, s.env.data(), zr(f * kY + k), v.data());
        }
      }
      for (size_t j = 0; j < sc.size(); ++j)
        EnvelopeRowAxpy(l, q, m_ + static_cast<int>(j), nd_, s.env.data(), zr(nf_ * kY + sc[j]), v.data());
      EnvelopeBackward(l, q, nd_, s.env.data(), v.data());
      for (int k = 0; k < nd_; ++k) (*z)(static_cast<size_t>(f) * nd_ + k) = v(nd_ - 1 - k);
    }
  });
}

void ClipLmSolver::ApplyK(const Vector& v, Vector* out) {
  const double s2 = s_pose_ * s_pose_;
  out->setZero(n_all_);
  FrameRanges(nf_, threads_, [&](int b0, int e0) {
    std::vector<double> vp, op;
    for (int f = b0; f < e0; ++f) {
      const FrameStep& s = steps_[f];
      const std::vector<int>& sc = shared_cols_[f];
      const int na = static_cast<int>(sc.size()), q = s.q;
      // The frame's unknowns in the elimination's order, times its Hessian (symmetric).
      vp.resize(q);
      op.resize(q);
      for (int k = 0; k < nd_; ++k) vp[Packed(k)] = v(static_cast<size_t>(f) * nd_ + k);
      for (int k = 0; k < kY; ++k) vp[nd_ + k] = v(n_theta_ + f * kY + k);
      for (int j = 0; j < na; ++j) vp[m_ + j] = sc[j] == held_ ? 0.0 : v(n_theta_ + n_y_ + sc[j]);
      EnvelopeSymmetricProduct(s.hp.data(), q, s.env.data(), vp.data(), op.data());
      auto ot = out->segment(static_cast<size_t>(f) * nd_, nd_);
      for (int k = 0; k < nd_; ++k) {  // the majoriser out, the exact term in
        ot(k) = op[Packed(k)] - h_theta_diag_[static_cast<size_t>(f) * nd_ + k] * vp[Packed(k)];
      }
      // theta's smoothness, gathered: out_k = s^2 sum_j c_(k - j + 1) r_j over the interior j
      // next to k, with r_j = v_(j+1) - 2 v_j + v_(j-1).
      for (int j = std::max(1, f - 1); j <= std::min(nf_ - 2, f + 1); ++j) {
        const double c = (j == f) ? -2.0 : 1.0;
        ot += (s2 * c) * (v.segment(static_cast<size_t>(j + 1) * nd_, nd_) -
                          2.0 * v.segment(static_cast<size_t>(j) * nd_, nd_) +
                          v.segment(static_cast<size_t>(j - 1) * nd_, nd_));
      }
      auto oy = out->segment(n_theta_ + f * kY, kY);
      for (int k = 0; k < kY; ++k) oy(k) = op[nd_ + k];
      for (int d = 0; d < 3; ++d) {
        if (f + d < nf_) oy += yy_[f][d] * v.segment(n_theta_ + (f + d) * kY, kY);
        if (d > 0 && f - d >= 0) oy += yy_[f - d][d].transpose() * v.segment(n_theta_ + (f - d) * kY, kY);
      }
      oa_[f].resize(na);
      for (int j = 0; j < na; ++j) oa_[f](j) = op[m_ + j];
    }
  });
  for (int f = 0; f < nf_; ++f) {
    for (size_t j = 0; j < shared_cols_[f].size(); ++j)
      (*out)(n_theta_ + n_y_ + shared_cols_[f][j]) += oa_[f](j);
  }
  for (size_t i = 0; i < n_all_; ++i) (*out)(i) += lam_[i] * v(i);
  for (int c = 0; c < ns_; ++c) (*out)(n_theta_ + n_y_ + c) += h_shared_[c] * v(n_theta_ + n_y_ + c);
  if (held_ >= 0) (*out)(n_theta_ + n_y_ + held_) = v(n_theta_ + n_y_ + held_);
  for (size_t i = n_theta_; i < n_theta_ + n_y_; ++i) {
    if (fixed_[i - n_theta_]) (*out)(i) = v(i);
  }
}

bool ClipLmSolver::Step(double lambda, Vector* delta_out, double* model_out) {
  // The diagonal of H in the y's and the shared unknowns: what the damping scales.
  std::vector<double> d_y(y_.size()), d_s(ns_, 0.0);
  for (int f = 0; f < nf_; ++f) {
    const FrameStep& s = steps_[f];
    for (int k = 0; k < kY; ++k)
      d_y[f * kY + k] = s.hp[static_cast<size_t>(nd_ + k) * s.q + nd_ + k] + yy_[f][0](k, k);
  }
  for (int f = 0; f < nf_; ++f) {
    const FrameStep& s = steps_[f];
    for (size_t j = 0; j < shared_cols_[f].size(); ++j)
      d_s[shared_cols_[f][j]] += s.hp[(m_ + j) * s.q + m_ + j];
  }
  held_ = HeldFocal();
  if (!Eliminate(lambda) || !FactorReduced(lambda, d_y, d_s)) return false;
  lam_.assign(n_all_, 0.0);  // the damping, diagonal
  for (int f = 0; f < nf_; ++f) {
    for (int k = 0; k < nd_; ++k) lam_[static_cast<size_t>(f) * nd_ + k] = steps_[f].dtheta_diag(k);
    for (int k = 0; k < kY; ++k)
      lam_[n_theta_ + f * kY + k] = fixed_[f * kY + k] ? 0.0 : Damp(lambda, d_y[f * kY + k]);
  }
  for (int c = 0; c < ns_; ++c) lam_[n_theta_ + n_y_ + c] = c == held_ ? 0.0 : Damp(lambda, d_s[c]);
  // Scratch of ApplyMInverse and ApplyK.
  xg_.assign(nf_, Vector());
  ra_.assign(nf_, Vector());
  oa_.assign(nf_, Vector());
  rhs_.resize(nf_ * kY + ns_);
  Vector bvec(n_all_);
  for (int f = 0; f < nf_; ++f) {
    bvec.segment(static_cast<size_t>(f) * nd_, nd_) = -steps_[f].g.head(nd_);
    bvec.segment(n_theta_ + f * kY, kY) = -steps_[f].g.tail(kY);
  }
  for (int c = 0; c < ns_; ++c) bvec(n_theta_ + n_y_ + c) = c == held_ ? 0.0 : -g_shared_[c];
  // Preconditioned conjugate gradients on K d = -g, started from M^-1 (-g).
  Vector delta, r(n_all_), z, pdir, kp;
  ApplyMInverse(bvec, &delta);
  if (s_pose_ > 0.0 && nf_ >= 3 && o_.linear_iterations > 0) {
    ApplyK(delta, &kp);
    r = bvec - kp;
    ApplyMInverse(r, &z);
    pdir = z;
    double rz = r.dot(z);
    const double tol = o_.linear_tolerance * bvec.norm();
    for (int it = 0; it < o_.linear_iterations && r.norm() > tol; ++it) {
      ApplyK(pdir, &kp);
      const double pk = pdir.dot(kp);
      if (!(pk > 0.0)) break;
      const double alpha = rz / pk;
      delta += alpha * pdir;
      r -= alpha * kp;
      ApplyMInverse(r, &z);
      const double rz2 = r.dot(z);
      pdir = z + (rz2 / rz) * pdir;
      rz = rz2;
    }
  }
  // The model's decrease: -g.d - 1/2 d.(K - damping).d.
  ApplyK(delta, &kp);
  double model = 0.0;
  for (size_t i = 0; i < n_all_; ++i)
    model += bvec(i) * delta(i) - 0.5 * delta(i) * (kp(i) - lam_[i] * delta(i));
  delta_out->swap(delta);
  *model_out = model;
  return true;
}

}  // namespace motionrecon::internal
