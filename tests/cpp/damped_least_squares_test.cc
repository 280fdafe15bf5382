// The pose solver's Levenberg-Marquardt (private header cpp/src/damped_least_squares.h).
#include "damped_least_squares.h"

#include <ceres/tiny_solver.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

namespace motionrecon::internal {
namespace {

// r_i = a_i . x + c_i sin(x_{k_i}) - b_i: nonlinear, with a block sparsity
// pattern: residual i depends on one block of 3 unknowns plus the shared last
// two ("limbs" and a "trunk"), like the frame problems.
class BlockProblem : public LeastSquaresFunction {
 public:
  static constexpr int kBlocks = 4, kBlock = 3, kShared = 2, kN = kBlocks * kBlock + kShared;
  static constexpr int kRowsPerBlock = 5, kM = kBlocks * kRowsPerBlock;
  explicit BlockProblem(unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n01;
    a_.assign(static_cast<size_t>(kM) * kN, 0.0);
    for (int r = 0; r < kM; ++r) {
      const int block = r / kRowsPerBlock;
      for (int k = 0; k < kBlock; ++k) a_[r * kN + block * kBlock + k] = n01(rng);
      for (int k = 0; k < kShared; ++k) a_[r * kN + kBlocks * kBlock + k] = n01(rng);
      b_.push_back(n01(rng));
      c_.push_back(0.5 * n01(rng));
      k_.push_back(block * kBlock + r % kBlock);
    }
  }
  int NumResiduals() const override { return kM; }
  int NumParameters() const override { return kN; }
  bool Evaluate(const double* x, double* r, double* jac) const override {
    for (int i = 0; i < kM; ++i) {
      double v = -b_[i] + c_[i] * std::sin(x[k_[i]]);
      for (int j = 0; j < kN; ++j) v += a_[i * kN + j] * x[j];
      r[i] = v;
      if (jac) {
        for (int j = 0; j < kN; ++j) jac[i * kN + j] = a_[i * kN + j];
        jac[i * kN + k_[i]] += c_[i] * std::cos(x[k_[i]]);
      }
    }
    return true;
  }
  // The envelope of J^T J: a block's unknowns start at the block, the
  // shared ones couple with everything.
  std::vector<int> Envelope() const {
    std::vector<int> env(kN);
    for (int j = 0; j < kN; ++j) env[j] = j < kBlocks * kBlock ? (j / kBlock) * kBlock : 0;
    return env;
  }

 private:
  std::vector<double> a_, b_, c_;
  std::vector<int> k_;
};

// The same objective for ceres::TinySolver: the prior as extra rows.
struct Stacked {
  using Scalar = double;
  enum { NUM_RESIDUALS = Eigen::Dynamic, NUM_PARAMETERS = Eigen::Dynamic };
  const BlockProblem* f;
  std::vector<double> prior;
  int NumResiduals() const { return f->NumResiduals() + f->NumParameters(); }
  int NumParameters() const { return f->NumParameters(); }
  bool operator()(const double* x, double* r, double* jac) const {
    const int m = f->NumResiduals(), n = f->NumParameters(), total = m + n;
    std::vector<double> rm(static_cast<size_t>(m) * n);
    f->Evaluate(x, r, jac ? rm.data() : nullptr);
    for (int k = 0; k < n; ++k) r[m + k] = std::sqrt(prior[k]) * x[k];
    if (jac) {
      for (int c = 0; c < n; ++c) {
        for (int i = 0; i < total; ++i)
          jac[c * total + i] = i < m ? rm[i * n + c] : (i - m == c ? std::sqrt(prior[c]) : 0.0);
      }
    }
    return true;
  }
};

std::vector<double> Prior() {
  std::vector<double> p(BlockProblem::kN, 0.3);
  p[BlockProblem::kN - 1] = 0.0;  // unknowns without a prior, like the camera
  p[BlockProblem::kN - 2] = 0.0;
  return p;
}

TEST(DampedLeastSquares, TakesTinySolversStepsWithThePriorAsADiagonal) {
  const BlockProblem f(3);
  const std::vector<double> prior = Prior();
  for (int iterations : {2, 3, 5}) {
    std::vector<double> x(BlockProblem::kN, 0.1);
    DampedLeastSquaresOptions o;
    o.max_iterations = iterations;
    o.function_tolerance = 0.0;
    DampedLeastSquaresWorkspace ws;
    const auto env = f.Envelope();
    const auto summary = SolveDampedLeastSquares(f, prior.data(), env.data(), o, x.data(), &ws);
    EXPECT_EQ(summary.status, DampedLeastSquaresSummary::kMaxIterations);

    Stacked stacked{&f, prior};
    ceres::TinySolver<Stacked> tiny;
    tiny.options.max_num_iterations = iterations;
    tiny.options.function_tolerance = 0.0;
    Eigen::VectorXd xt = Eigen::VectorXd::Constant(BlockProblem::kN, 0.1);
    const auto tiny_summary = tiny.Solve(stacked, &xt);
    EXPECT_EQ(summary.iterations, tiny_summary.iterations);
    EXPECT_NEAR(summary.final_cost, tiny_summary.final_cost, 1e-12 * tiny_summary.final_cost);
    for (int k = 0; k < BlockProblem::kN; ++k)
      EXPECT_NEAR(x[k], xt[k], 1e-10) << "after " << iterations << ", x" << k;
  }
}

TEST(DampedLeastSquares, AWrongEnvelopeIsCaughtByTheCheck) {
  const BlockProblem f(3);
  std::vector<int> diagonal(BlockProblem::kN);
  for (int i = 0; i < BlockProblem::kN; ++i) diagonal[i] = i;  // claims no coupling at all
  std::vector<double> x(BlockProblem::kN, 0.1), r(f.NumResiduals());
  std::vector<double> jac(static_cast<size_t>(f.NumResiduals()) * BlockProblem::kN);
  ASSERT_TRUE(f.Evaluate(x.data(), r.data(), jac.data()));
  EXPECT_NE(EnvelopeViolation(jac.data(), f.NumResiduals(), BlockProblem::kN, diagonal.data()), "");
  const auto env = f.Envelope();
  EXPECT_EQ(EnvelopeViolation(jac.data(), f.NumResiduals(), BlockProblem::kN, env.data()), "");
}

TEST(DampedLeastSquares, EnvelopeAndDenseGiveTheSameMinimum) {
  const BlockProblem f(11);
  const std::vector<double> prior = Prior();
  DampedLeastSquaresOptions o;
  o.function_tolerance = 0.0;
  o.parameter_tolerance = 1e-15;
  o.gradient_tolerance = 1e-14;
  o.max_iterations = 500;
  std::vector<double> xe(BlockProblem::kN, 0.0), xd(BlockProblem::kN, 0.0);
  DampedLeastSquaresWorkspace ws;
  const auto env = f.Envelope();
  const auto se = SolveDampedLeastSquares(f, prior.data(), env.data(), o, xe.data(), &ws);
  const auto sd = SolveDampedLeastSquares(f, prior.data(), nullptr, o, xd.data(), &ws);
  EXPECT_NE(se.status, DampedLeastSquaresSummary::kMaxIterations);
  EXPECT_LT(se.final_cost, 0.5 * se.initial_cost);
  EXPECT_NEAR(se.final_cost, sd.final_cost, 1e-12);
  // Both minimise to ~sqrt(machine eps) in x (steps are accepted on the cost).
  for (int k = 0; k < BlockProblem::kN; ++k) EXPECT_NEAR(xe[k], xd[k], 1e-7) << k;
  // A minimum: the gradient J^T r + P x vanishes.
  std::vector<double> r(BlockProblem::kM), jac(BlockProblem::kM * BlockProblem::kN);
  f.Evaluate(xe.data(), r.data(), jac.data());
  for (int k = 0; k < BlockProblem::kN; ++k) {
    double g = prior[k] * xe[k];
    for (int i = 0; i < BlockProblem::kM; ++i) g += jac[i * BlockProblem::kN + k] * r[i];
    EXPECT_NEAR(g, 0.0, 1e-6) << k;
  }
}

// Linear residuals: the minimum of |A x - b|^2 + sum p x^2 in closed form.
class Linear : public LeastSquaresFunction {
 public:
  Linear(Eigen::MatrixXd a, Eigen::VectorXd b) : a_(std::move(a)), b_(std::move(b)) {}
  int NumResiduals() const override { return static_cast<int>(a_.rows()); }
  int NumParameters() const override { return static_cast<int>(a_.cols()); }
  bool Evaluate(const double* x, double* r, double* jac) const override {
    const Eigen::VectorXd v = a_ * Eigen::Map<const Eigen::VectorXd>(x, a_.cols()) - b_;
    for (int i = 0; i < v.size(); ++i) r[i] = v[i];
    if (jac) {
      for (int i = 0; i < a_.rows(); ++i)
        for (int j = 0; j < a_.cols(); ++j) jac[i * a_.cols() + j] = a_(i, j);
    }
    // Undefined beyond x_0 = 5: steps there must be rejected.
    return x[0] < 5.0;
  }

 private:
  Eigen::MatrixXd a_;
  Eigen::VectorXd b_;
};

TEST(DampedLeastSquares, LinearProblemReachesTheClosedFormMinimum) {
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  Eigen::MatrixXd a(12, 6);
  Eigen::VectorXd b(12), p(6);
  for (int i = 0; i < a.size(); ++i) a.data()[i] = n01(rng);
  for (int i = 0; i < b.size(); ++i) b[i] = n01(rng);
  p << 0.5, 0.5, 0.0, 2.0, 0.0, 1e-3;
  const Eigen::VectorXd expected =
      (a.transpose() * a + Eigen::MatrixXd(p.asDiagonal())).ldlt().solve(a.transpose() * b);
  const Linear f(a, b);
  std::vector<double> x(6, 0.0);
  DampedLeastSquaresOptions o;
  o.function_tolerance = 0.0;
  o.parameter_tolerance = 1e-15;
  o.gradient_tolerance = 1e-14;
  o.max_iterations = 500;
  DampedLeastSquaresWorkspace ws;
  SolveDampedLeastSquares(f, p.data(), nullptr, o, x.data(), &ws);
  // Steps are accepted on the cost, which resolves x to ~sqrt(machine eps).
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(x[k], expected[k], 5e-8) << k;
}

TEST(DampedLeastSquares, AnOddNumberOfResidualsWorksToo) {
  // The normal equations take rows in pairs; the last of an odd count pairs with zeros.
  std::mt19937 rng(9);
  std::normal_distribution<double> n01;
  Eigen::MatrixXd a(7, 3);
  Eigen::VectorXd b(7), p(3);
  for (int i = 0; i < a.size(); ++i) a.data()[i] = n01(rng);
  for (int i = 0; i < b.size(); ++i) b[i] = n01(rng);
  p << 0.2, 0.0, 1.0;
  const Eigen::VectorXd expected =
      (a.transpose() * a + Eigen::MatrixXd(p.asDiagonal())).ldlt().solve(a.transpose() * b);
  const Linear f(a, b);
  std::vector<double> x(3, 0.0);
  DampedLeastSquaresOptions o;
  o.function_tolerance = 0.0;
  o.parameter_tolerance = 1e-15;
  o.gradient_tolerance = 1e-14;
  o.max_iterations = 500;
  DampedLeastSquaresWorkspace ws;
  SolveDampedLeastSquares(f, p.data(), nullptr, o, x.data(), &ws);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(x[k], expected[k], 5e-8) << k;
}

TEST(DampedLeastSquares, AStartThatCannotBeEvaluatedIsReported) {
  Eigen::MatrixXd a = Eigen::MatrixXd::Identity(2, 2);
  const Linear f(a, Eigen::Vector2d(1.0, 2.0));
  std::vector<double> x = {6.0, 0.0}, prior = {0.0, 0.0};
  DampedLeastSquaresWorkspace ws;
  const auto s = SolveDampedLeastSquares(f, prior.data(), nullptr, {}, x.data(), &ws);
  EXPECT_EQ(s.status, DampedLeastSquaresSummary::kInvalidStart);
  EXPECT_EQ(x[0], 6.0);
}

TEST(DampedLeastSquares, StepsWhereTheFunctionFailsAreRejected) {
  // The unconstrained minimum x_0 = 9 lies where f fails: the solve stays
  // below 5 (every step beyond is rejected) and ends at a finite cost lower
  // than the start.
  Eigen::MatrixXd a = Eigen::MatrixXd::Identity(2, 2);
  const Linear f(a, Eigen::Vector2d(9.0, 2.0));
  std::vector<double> x = {0.0, 0.0}, prior = {0.0, 0.0};
  DampedLeastSquaresOptions o;
  o.initial_trust_region_radius = 1e8;  // the first step goes straight to 9
  DampedLeastSquaresWorkspace ws;
  const auto s = SolveDampedLeastSquares(f, prior.data(), nullptr, o, x.data(), &ws);
  EXPECT_LT(x[0], 5.0);
  EXPECT_GT(x[0], 3.0);
  EXPECT_TRUE(std::isfinite(s.final_cost));
  EXPECT_LT(s.final_cost, s.initial_cost);
}

}  // namespace
}  // namespace motionrecon::internal
