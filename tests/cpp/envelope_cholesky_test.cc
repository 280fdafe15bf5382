// The envelope Cholesky kernels (private header cpp/src/envelope_cholesky.h), against
// Eigen's dense factorisation on matrices shaped like the solvers' frame blocks.
#include "envelope_cholesky.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>
#include <vector>

namespace motionrecon::internal {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// J^T J + I for a J whose rows each touch one "limb" of 4 unknowns and the "trunk" (the
// 3 unknowns after the limbs), then `tail` unknowns that every row touches (a camera): the
// envelope of a frame block with limbs first.
MatrixXd FrameLike(int limbs, int tail, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01;
  const int n = 4 * limbs + 3 + tail;
  MatrixXd j = MatrixXd::Zero(6 * limbs, n);
  for (int r = 0; r < j.rows(); ++r) {
    const int limb = r / 6;
    for (int k = 0; k < 4; ++k) j(r, 4 * limb + k) = n01(rng);
    for (int k = 4 * limbs; k < n; ++k) j(r, k) = n01(rng);
  }
  return j.transpose() * j + MatrixXd::Identity(n, n);
}

// Three limbs of 4 and a trunk of 3 (k = 15 unknowns to factor), then 3 trailing ones: a
// camera that every row touches, an anchor that only the last limb's rows touch (its row's
// envelope starts inside the factored block) and one that touches the camera alone (its row
// starts past the block).
MatrixXd WithTrailingEnvelopes(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01;
  const int k = 15, n = k + 3;
  MatrixXd j = MatrixXd::Zero(6 * 3 + 4, n);
  for (int r = 0; r < 18; ++r) {
    const int limb = r / 6;
    for (int c = 0; c < 4; ++c) j(r, 4 * limb + c) = n01(rng);
    for (int c = 12; c < k + 1; ++c) j(r, c) = n01(rng);
    if (limb == 2) j(r, k + 1) = n01(rng);
  }
  for (int r = 18; r < 22; ++r) j(r, k) = n01(rng), j(r, k + 2) = n01(rng);
  return j.transpose() * j + MatrixXd::Identity(n, n);
}

std::vector<double> RowMajorLower(const MatrixXd& a) {
  const int n = static_cast<int>(a.rows());
  std::vector<double> out(static_cast<size_t>(n) * n, 0.0);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j <= i; ++j) out[static_cast<size_t>(i) * n + j] = a(i, j);
  }
  return out;
}

TEST(EnvelopeCholeskyTest, FindsTheSmallestEnvelope) {
  const MatrixXd a = FrameLike(3, 2, 1);
  const std::vector<double> l = RowMajorLower(a);
  std::vector<int> env(a.rows());
  FindEnvelope(l.data(), static_cast<int>(a.rows()), env.data());
  // Each limb's rows start at the limb; the trunk's and the tail's rows at 0.
  for (int limb = 0; limb < 3; ++limb) {
    for (int k = 0; k < 4; ++k) EXPECT_EQ(env[4 * limb + k], 4 * limb) << limb << " " << k;
  }
  for (int i = 12; i < a.rows(); ++i) EXPECT_EQ(env[i], 0) << i;
}

TEST(EnvelopeCholeskyTest, FullFactorAndSolveMatchEigen) {
  const MatrixXd a = FrameLike(4, 3, 2);
  const int n = static_cast<int>(a.rows());
  std::vector<double> l = RowMajorLower(a);
  std::vector<int> env(n);
  FindEnvelope(l.data(), n, env.data());
  ASSERT_TRUE(EnvelopeCholesky(l.data(), n, env.data()));
  const MatrixXd ref = a.llt().matrixL();
  for (int i = 0; i < n; ++i) {
    for (int j = env[i]; j <= i; ++j) EXPECT_NEAR(l[static_cast<size_t>(i) * n + j], ref(i, j), 1e-10);
    for (int j = 0; j < env[i]; ++j) EXPECT_NEAR(ref(i, j), 0.0, 1e-12) << "fill outside the envelope";
  }
  const VectorXd b = VectorXd::LinSpaced(n, -1.0, 2.0);
  VectorXd x = b;
  EnvelopeForward(l.data(), n, n, env.data(), x.data());
  EnvelopeBackward(l.data(), n, n, env.data(), x.data());
  EXPECT_LT((a * x - b).norm(), 1e-10 * b.norm());
}

void ExpectTheSchurComplement(const MatrixXd& a, int k) {
  const int n = static_cast<int>(a.rows());
  std::vector<double> l = RowMajorLower(a);
  std::vector<int> env(n);
  FindEnvelope(l.data(), n, env.data());
  ASSERT_TRUE(PartialEnvelopeCholesky(l.data(), n, k, env.data()));
  const MatrixXd a11 = a.topLeftCorner(k, k), a21 = a.bottomLeftCorner(n - k, k);
  const MatrixXd schur = a.bottomRightCorner(n - k, n - k) - a21 * a11.llt().solve(a21.transpose());
  for (int i = 0; i < n - k; ++i) {
    for (int j = 0; j <= i; ++j) EXPECT_NEAR(l[static_cast<size_t>(k + i) * n + k + j], schur(i, j), 1e-9);
  }
  // The rows past k hold W^T with W = L11^-1 A12: W^T u and u - W d.
  const MatrixXd w = a11.llt().matrixL().solve(a21.transpose());
  const VectorXd u = VectorXd::LinSpaced(k, 0.5, -1.5);
  VectorXd v = u;
  for (int i = 0; i < n - k; ++i) {
    EXPECT_NEAR(EnvelopeRowDot(l.data(), n, k + i, k, env.data(), u.data()), w.col(i).dot(u), 1e-9);
    EnvelopeRowAxpy(l.data(), n, k + i, k, env.data(), 0.25 * (i + 1), v.data());
  }
  VectorXd d(n - k);
  for (int i = 0; i < n - k; ++i) d(i) = 0.25 * (i + 1);
  EXPECT_LT((v - (u - w * d)).norm(), 1e-9);
}

TEST(EnvelopeCholeskyTest, PartialFactorGivesTheSchurComplement) {
  const MatrixXd a = FrameLike(4, 5, 3);
  ExpectTheSchurComplement(a, static_cast<int>(a.rows()) - 5);
}

TEST(EnvelopeCholeskyTest, PartialFactorOfRowsThatStartInsideOrPastTheBlock) {
  const MatrixXd a = WithTrailingEnvelopes(6);
  std::vector<double> l = RowMajorLower(a);
  std::vector<int> env(a.rows());
  FindEnvelope(l.data(), static_cast<int>(a.rows()), env.data());
  ASSERT_EQ(env[16], 8);   // the last limb's anchor
  ASSERT_EQ(env[17], 15);  // the camera's alone: past the factored block
  ExpectTheSchurComplement(a, 15);
}

TEST(EnvelopeCholeskyTest, SymmetricProductFromTheLowerTriangleMatchesTheDenseOne) {
  const MatrixXd a = FrameLike(3, 4, 5);
  const int n = static_cast<int>(a.rows());
  const std::vector<double> l = RowMajorLower(a);
  std::vector<int> env(n);
  FindEnvelope(l.data(), n, env.data());
  const VectorXd x = VectorXd::LinSpaced(n, -2.0, 1.0);
  VectorXd y = VectorXd::Constant(n, 7.0);  // overwritten, not added to
  EnvelopeSymmetricProduct(l.data(), n, env.data(), x.data(), y.data());
  EXPECT_LT((y - a * x).norm(), 1e-12 * (a * x).norm());
}

TEST(EnvelopeCholeskyTest, RefusesAMatrixThatIsNotPositiveDefinite) {
  MatrixXd a = FrameLike(2, 1, 4);
  a(5, 5) = -1.0;
  std::vector<double> l = RowMajorLower(a);
  std::vector<int> env(a.rows());
  FindEnvelope(l.data(), static_cast<int>(a.rows()), env.data());
  EXPECT_FALSE(EnvelopeCholesky(l.data(), static_cast<int>(a.rows()), env.data()));
}

}  // namespace
}  // namespace motionrecon::internal
