#include "s3o/fine/vertex_colours.h"

#include <gtest/gtest.h>

#include "s3o/core/error.h"
#include "s3o/energies/texture.h"
#include "s3o/fine/motion_and_shape.h"
#include "s3o/fine/test_scenes.h"

namespace s3o {
namespace {

using testing::quadruped_model;

struct PaintedScene {
  ArticulatedModel truth = quadruped_model(1);
  Eigen::MatrixXd paint = testing::striped_colours(truth);
  Footage footage = testing::coloured_footage(truth, paint);
};

// The visible side of the body is coloured as the frame shows it; the far side is not.
TEST(FineVertexColours, VisibleVerticesTakeTheColourTheFrameShows) {
  const PaintedScene scene;
  const Observations obs = make_observations(scene.footage, Flow{}, 1e-4, true);
  ASSERT_TRUE(obs.frames[0].texture);
  EXPECT_FALSE(make_observations(scene.footage, Flow{}).frames[0].texture);  // only when asked
  FitState state = make_fit_state(scene.truth);
  const int N = state.num_vertices();
  const int count = estimate_vertex_colours(state, obs, {0});
  EXPECT_GT(count, N / 4);
  EXPECT_LT(count, 3 * N / 4);  // a side view sees about half
  ASSERT_EQ(state.colours.rows(), N);
  // The painted colour, in the texture's space, against what was estimated: close for
  // most vertices (the blur and the faces' interpolation soften the stripes), and far
  // closer than another vertex's paint.
  auto texture_of = [&](int n) {
    cv::Mat bgr(1, 1, CV_8UC3);
    for (int c = 0; c < 3; ++c) bgr.at<cv::Vec3b>(0, 0)[c] = cv::saturate_cast<uint8_t>(scene.paint(n, c));
    const cv::Vec3f t = texture_image(bgr, 0).at<cv::Vec3f>(0, 0);
    return Eigen::Vector3d(t[0], t[1], t[2]);
  };
  std::vector<double> own, other;
  for (int n = 0; n < N; ++n) {
    if (!state.coloured[n]) continue;
    const Eigen::Vector3d got = state.colours.row(n).transpose();
    own.push_back((texture_of(n) - got).norm());
    other.push_back((texture_of((n + N / 2) % N) - got).norm());
  }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  EXPECT_LT(median(own), 0.15);
  EXPECT_LT(median(own), 0.4 * median(other)) << median(other);
  EXPECT_THROW(estimate_vertex_colours(state, obs, {1}), InputError);
}

// A leg twisted about its own axis looks nearly the same in the silhouette; its stripes
// do not. The texture term turns the twist back, and leaves out what it cannot see.
TEST(FineVertexColours, TheTextureTermTurnsBackATwistTheSilhouetteMisses) {
  const PaintedScene scene;
  const Observations obs = make_observations(scene.footage, Flow{}, 1e-4, true);
  const int leg = testing::bone_named(scene.truth.skeleton, "pair");
  ASSERT_GE(leg, 1);
  FitState start = make_fit_state(scene.truth);
  estimate_vertex_colours(start, obs, {0});
  auto solved_twist = [&](double texture, int* blocks) {
    EnergyOptions e;
    e.texture = texture;
    return testing::solved_twist(start, obs, e, leg, 0.4, blocks);
  };
  int without_blocks = 0, with_blocks = 0;
  const double without = solved_twist(0, &without_blocks), with = solved_twist(20, &with_blocks);
  EXPECT_GT(with_blocks, without_blocks);
  EXPECT_GT(without, 0.1) << "the silhouette alone should see little of a twist";
  EXPECT_LT(with, 0.5 * without) << without;
  // Without colours in the state the term has nothing to compare with: the same fit.
  const FitState plain = make_fit_state(scene.truth);
  EnergyOptions e;
  e.texture = 20;
  SolveRequest request;
  request.frames = {0};
  FitState a = plain, b = plain;
  EXPECT_EQ(solve_energy(a, obs, e, request).residual_blocks,
            solve_energy(b, obs, EnergyOptions(), request).residual_blocks);
  // The joint solve has it; the frame-by-frame tracking does not (EnergyOptions::texture).
  EXPECT_GT(FineOptions::default_energy().texture, 0);
  EXPECT_EQ(FineOptions::default_tracking().energy.texture, 0);
  EnergyOptions bad;
  bad.texture = -1;
  EXPECT_THROW(bad.Check(), InputError);
  bad.texture = 1;
  bad.texture_stride = 0;
  EXPECT_THROW(bad.Check(), InputError);
}

}  // namespace
}  // namespace s3o
