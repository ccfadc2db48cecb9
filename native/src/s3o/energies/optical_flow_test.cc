#include "s3o/energies/optical_flow.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include <gtest/gtest.h>

#include "s3o/core/testing.h"
#include "s3o/energies/posed_residual.h"
#include "s3o/energies/robust_loss.h"
#include "s3o/energies/test_gradients.h"
#include "s3o/flow/flow.h"

namespace s3o {
namespace {

const PinholeCamera kCamera = PinholeCamera::from_focal(300, 200, 160);

Eigen::Vector3d unproject(double u, double v, double z) {
  return Eigen::Vector3d((u - kCamera.cx) * z / kCamera.fx, (v - kCamera.cy) * z / kCamera.fy, z);
}

OpticalFlowTerm term_with(const cv::Mat& flow) {
  OpticalFlowTerm term;
  term.flow = std::make_shared<cv::Mat>(flow);
  term.projection = FocalProjection::from_camera(kCamera);
  return term;
}

double evaluate(const OpticalFlowTerm& term, Eigen::Vector3d X0, Eigen::Vector3d X1, double* r) {
  double focal = kCamera.fx;
  ResidualBlock block = make_point_residual(term, {X0.data(), X1.data()}, &focal);
  EXPECT_TRUE(block.cost->Evaluate(block.parameters.data(), r, nullptr));
  return std::hypot(r[0], r[1]);
}

TEST(EnergiesOpticalFlow, ZeroWhenTheVertexMovesWithAConstantFlow) {
  // Flow convention (flow/flow.h): forward[t](p) = d with p + d the same point in t + 1.
  const cv::Mat flow(160, 200, CV_32FC2, cv::Scalar(3.0, -2.0));
  const OpticalFlowTerm term = term_with(flow);
  double r[2];
  // X moves so that its projection goes from (60.3, 90.6) to (63.3, 88.6), at another depth.
  EXPECT_NEAR(evaluate(term, unproject(60.3, 90.6, 4.0), unproject(63.3, 88.6, 4.5), r), 0, 1e-9);
  // Moving the other way costs twice the flow.
  evaluate(term, unproject(60.3, 90.6, 4.0), unproject(57.3, 92.6, 4.0), r);
  EXPECT_NEAR(r[0], -6, 1e-9);
  EXPECT_NEAR(r[1], 4, 1e-9);
}

TEST(EnergiesOpticalFlow, AgreesWithTheFlowModulesConventionOnAShiftedImage) {
  // Frame t + 1 is frame t shifted 3 px to the right: the flow is +3 in x.
  const cv::Mat a = testing::texture(cv::Size(200, 160), 9);
  cv::Mat b = cv::Mat::zeros(a.size(), a.type());
  a(cv::Rect(0, 0, 197, 160)).copyTo(b(cv::Rect(3, 0, 197, 160)));
  const cv::Mat flow = compute_flow(a, b, FlowOptions{});
  const OpticalFlowTerm term = term_with(flow);
  std::vector<double> right, left;
  for (double u = 40.3; u < 160; u += 13.1)
    for (double v = 30.7; v < 130; v += 11.3) {
      double r[2];
      right.push_back(evaluate(term, unproject(u, v, 4), unproject(u + 3, v, 4), r));
      left.push_back(evaluate(term, unproject(u, v, 4), unproject(u - 3, v, 4), r));
    }
  std::nth_element(right.begin(), right.begin() + right.size() / 2, right.end());
  std::nth_element(left.begin(), left.begin() + left.size() / 2, left.end());
  EXPECT_LT(right[right.size() / 2], 0.5);
  EXPECT_GT(left[left.size() / 2], 5.0);
}

TEST(EnergiesOpticalFlow, DerivativesMatchNumericOnASmoothFlow) {
  cv::Mat flow(160, 200, CV_32FC2);
  for (int j = 0; j < 160; ++j)
    for (int i = 0; i < 200; ++i)
      flow.at<cv::Vec2f>(j, i) = cv::Vec2f(2 * std::sin(0.05 * i) + 0.01 * j, std::cos(0.04 * j));
  OpticalFlowTerm term = term_with(flow);
  term.weight = 0.7;
  double focal = kCamera.fx;
  Eigen::Vector3d X0 = unproject(77.3, 64.2, 3.5), X1 = unproject(79.1, 66.6, 3.7);
  ResidualBlock block = make_point_residual(term, {X0.data(), X1.data()}, &focal);
  EXPECT_TRUE(testing::jacobians_match_central_differences(*block.cost, block.parameters, 1e-4));
  Eigen::Vector3d behind(0, 0, -2);
  ResidualBlock bad = make_point_residual(term, {X0.data(), behind.data()}, &focal);
  double r[2];
  EXPECT_FALSE(bad.cost->Evaluate(bad.parameters.data(), r, nullptr));
}

TEST(EnergiesOpticalFlow, SelectionKeepsVisibleReliableVertices) {
  Eigen::MatrixXd uv(6, 2);
  uv << 10.5, 10.5, 50.5, 10.5, 10.5, 50.5, 250, 10, 12.5, 12.5, 14.5, 14.5;
  const std::vector<uint8_t> visible = {1, 1, 0, 1, 1, 1};
  cv::Mat valid(160, 200, CV_8UC1, cv::Scalar(255));
  valid.at<uint8_t>(10, 50) = 0;  // vertex 1's pixel is unreliable
  EXPECT_EQ(flow_vertices(visible, uv, valid), (std::vector<int>{0, 4, 5}));
  FlowSelectionOptions o;
  o.stride = 2;
  o.offset = 1;
  EXPECT_EQ(flow_vertices(visible, uv, valid, o), (std::vector<int>{4}));
  o = FlowSelectionOptions{};
  o.reliable_only = false;
  EXPECT_EQ(flow_vertices(visible, uv, cv::Mat(), o), (std::vector<int>{0, 1, 3, 4, 5}));
  EXPECT_THROW(flow_vertices(visible, uv, cv::Mat()), InputError);
}

TEST(EnergiesOpticalFlow, SurfaceFlowSamplesAtTheProjection) {
  const cv::Mat flow(160, 200, CV_32FC2, cv::Scalar(1.5, -0.5));
  Eigen::MatrixXd uv(2, 2);
  uv << 20.2, 30.1, 40, 50;
  const Eigen::MatrixXd F = surface_flow(flow, uv, {1, 0});
  EXPECT_NEAR(F(0, 0), 1.5, 1e-6);
  EXPECT_NEAR(F(0, 1), -0.5, 1e-6);
  EXPECT_EQ(F(1, 0), 0.0);
}

TEST(EnergiesRobustLoss, NamedLossesAndTheirCheck) {
  LossOptions o;
  std::unique_ptr<ceres::LossFunction> cauchy(make_loss(o));
  ASSERT_TRUE(cauchy);
  double rho[3];
  cauchy->Evaluate(100.0, rho);  // s = r^2 = 100 with scale 1: log(1 + 100)
  EXPECT_NEAR(rho[0], std::log1p(100.0), 1e-9);
  o.type = "huber";
  std::unique_ptr<ceres::LossFunction> huber(make_loss(o));
  huber->Evaluate(100.0, rho);  // 2 |r| - 1 beyond the scale
  EXPECT_NEAR(rho[0], 2 * 10.0 - 1, 1e-9);
  o.type = "none";
  EXPECT_EQ(make_loss(o), nullptr);
  o.type = "tukey";
  EXPECT_THROW(make_loss(o), InputError);
}

}  // namespace
}  // namespace s3o
