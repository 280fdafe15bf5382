// Analytic vs numeric Jacobians of a Ceres cost function, for the C++ tests.
#pragma once

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

namespace motionrecon::testing {

// Every parameter block's Jacobian against Ceres' numeric one, with an absolute and a
// relative tolerance (the checker's relative test alone flags structural zeros).
inline void ExpectGradientsMatch(const ceres::CostFunction& cost, const std::vector<const double*>& params,
                                 const std::string& label, double tolerance = 1e-6) {
  ceres::NumericDiffOptions nd;
  nd.relative_step_size = 1e-7;
  const std::vector<const ceres::Manifold*>* no_manifolds = nullptr;
  ceres::GradientChecker checker(&cost, no_manifolds, nd);
  ceres::GradientChecker::ProbeResults results;
  checker.Probe(params.data(), 1e-5, &results);
  ASSERT_EQ(results.jacobians.size(), params.size()) << label;
  for (size_t b = 0; b < params.size(); ++b) {
    const auto& a = results.jacobians[b];
    const auto& n = results.numeric_jacobians[b];
    const double worst = (a - n).cwiseAbs().maxCoeff();
    EXPECT_LT(worst, tolerance * std::max(1.0, n.cwiseAbs().maxCoeff())) << label << " block " << b;
  }
}

}  // namespace motionrecon::testing
