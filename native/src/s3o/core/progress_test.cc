#include "s3o/core/progress.h"

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "s3o/core/testing.h"

namespace s3o {
namespace {

using testing::recording;
using testing::Report;

TEST(Progress, ASubStepMapsItsFractionOntoItsShare) {
  std::vector<Report> lines;
  const Progress p = recording(&lines);
  p.sub(0.5, 0.75).report("fine", 0.5, "half way");
  p.sub(0.5, 0.75).sub(0, 0.5).report("fine", 1, "nested");
  p.report("fine", 2, "clamped");
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_DOUBLE_EQ(lines[0].fraction, 0.625);
  EXPECT_DOUBLE_EQ(lines[1].fraction, 0.625);
  EXPECT_DOUBLE_EQ(lines[2].fraction, 1);
  EXPECT_EQ(lines[0].message, "half way");
  // Mapping one phase only: the others keep their own fraction.
  lines.clear();
  const Progress lift = p.sub(0.5, 1, "fine");
  lift.report("fine", 0, "fit");
  lift.report("skeleton_update", 0.25, "M-step");
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_DOUBLE_EQ(lines[0].fraction, 0.5);
  EXPECT_DOUBLE_EQ(lines[1].fraction, 0.25);
  EXPECT_EQ(lines[1].phase, "skeleton_update");
}

TEST(Progress, APrefixedViewNamesItsRunAndKeepsTheRest) {
  std::vector<Report> lines;
  auto token = std::make_shared<CancelToken>();
  const Progress p = recording(&lines, token);
  const Progress second = p.sub(0.5, 1).prefixed("lift 2 of 2: ");
  second.report("coarse", 0.5, "lifting");
  second.prefixed("again: ").report("coarse", 1, "done");
  p.report("coarse", 0, "unprefixed");
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0].phase, "coarse");
  EXPECT_EQ(lines[0].message, "lift 2 of 2: lifting");
  EXPECT_DOUBLE_EQ(lines[0].fraction, 0.75);
  EXPECT_EQ(lines[1].message, "lift 2 of 2: again: done");
  EXPECT_EQ(lines[2].message, "unprefixed");
  // It shares the token: cancelling the whole cancels the view.
  token->cancel();
  EXPECT_TRUE(second.cancelled());
  EXPECT_THROW(second.check(), Cancelled);
  // Without a callback it reports nothing and still checks.
  EXPECT_NO_THROW(Progress().prefixed("x: ").report("coarse", 0.5, "quiet"));
}

TEST(Progress, ALogPrintsEachPhaseItsStepsItsEndAndARestart) {
  ProgressLog log;
  std::vector<int> shown;
  for (int p : {0, 4, 10, 15, 21, 99, 100, 100}) shown.push_back(log.take("coarse", p));
  EXPECT_EQ(shown, (std::vector<int>{1, 0, 1, 0, 1, 1, 1, 0}));
  // The second lift's coarse model begins again from 0: shown, then every 10 points.
  EXPECT_TRUE(log.take("coarse", 0));
  EXPECT_FALSE(log.take("coarse", 5));
  EXPECT_TRUE(log.take("coarse", 12));
  // A small step back is not a restart; another phase always shows.
  EXPECT_FALSE(log.take("coarse", 8));
  EXPECT_TRUE(log.take("fine", 8));
  EXPECT_TRUE(log.take("coarse", 8));
}

}  // namespace
}  // namespace s3o
