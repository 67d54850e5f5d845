// DelayWatch: how many frames a camera takes to show a command, measured from the
// frame means after big steps.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "control/delay_watch.hpp"

namespace {

using nae::DelayWatch;
using nae::DelayWatchParams;

// Frame means after a command from `before` to `after` (8-bit) that the camera shows
// from frame `first_new` on (frames counted from 1); `partial`: the frame before it is
// exposed across the change (halfway); 0.3 % noise.
std::vector<double> means_after(double before, double after, unsigned first_new, bool partial,
                                unsigned frames, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(1.0, 0.003);
  std::vector<double> out;
  for (unsigned k = 1; k <= frames; ++k) {
    double m = k >= first_new ? after : before;
    if (partial && k + 1 == first_new) m = 0.5 * (before + after);
    out.push_back(m * noise(rng));
  }
  return out;
}

// Feeds frames until the watch says the command showed; returns that frame (0: never).
unsigned run(DelayWatch* w, double step_stops, double before, const std::vector<double>& means) {
  w->command(step_stops, before);
  for (unsigned k = 1; k <= means.size(); ++k)
    if (w->frame(k, means[k - 1])) return k;
  return 0;
}

TEST(DelayWatch, MeasuresTheFirstFrameThatShowsABigStep) {
  for (unsigned first_new : {1u, 2u, 3u, 5u, 8u}) {
    DelayWatch w;
    const unsigned shown = run(&w, -3.0, 230.0, means_after(230.0, 90.0, first_new, false, 20));
    EXPECT_EQ(shown, first_new + 1) << "first_new " << first_new;
    EXPECT_EQ(w.needed_settle(), first_new >= 1 ? first_new - 1 : 0) << "first_new " << first_new;
    EXPECT_EQ(w.measurements(), 1u);
    EXPECT_FALSE(w.waiting());
  }
}

TEST(DelayWatch, AFrameExposedAcrossTheChangeIsNotTakenAsTheNewLevel) {
  DelayWatch w;
  // Frame 4 is halfway (moved, but not yet at the level frame 5 and 6 agree on).
  run(&w, 2.0, 60.0, means_after(60.0, 160.0, 5, true, 20));
  EXPECT_EQ(w.needed_settle(), 4u);
}

TEST(DelayWatch, KeepsTheLargestDelayMeasured) {
  DelayWatch w;
  run(&w, -2.0, 200.0, means_after(200.0, 80.0, 6, false, 20));
  run(&w, 2.0, 80.0, means_after(80.0, 200.0, 2, false, 20));
  EXPECT_EQ(w.needed_settle(), 5u);
  EXPECT_EQ(w.measurements(), 2u);
}

TEST(DelayWatch, SmallStepsAndStepsThatCannotMoveTheMeanAreNotTimed) {
  DelayWatch w;
  w.command(0.5, 120.0);  // below min_step_stops
  EXPECT_FALSE(w.waiting());
  EXPECT_TRUE(w.frame(1, 200.0));
  w.command(2.0, 250.0);  // clipped: cannot get brighter
  EXPECT_FALSE(w.waiting());
  w.command(-2.0, 8.0);  // near black
  EXPECT_FALSE(w.waiting());
  w.command(2.0, 8.0);
  EXPECT_FALSE(w.waiting());
  w.command(-2.0, 250.0);  // a clipped frame does get darker: timed
  EXPECT_TRUE(w.waiting());
  w.command(std::nan(""), 120.0);
  EXPECT_FALSE(w.waiting());
  w.command(2.0, -1.0);  // mean unknown
  EXPECT_FALSE(w.waiting());
  EXPECT_EQ(w.measurements(), 0u);
}

TEST(DelayWatch, AMoveAgainstTheCommandIsNotAResponse) {
  DelayWatch w;
  // Commanded darker, the scene got brighter (a light came on).
  EXPECT_EQ(run(&w, -2.0, 100.0, means_after(100.0, 180.0, 2, false, 10)), 0u);
  EXPECT_TRUE(w.waiting());
  EXPECT_EQ(w.needed_settle(), 0u);
}

TEST(DelayWatch, StopsTimingAfterCommandsThatNeverShow) {
  DelayWatchParams p;
  DelayWatch w(p);
  for (unsigned i = 0; i < p.max_give_ups; ++i) {
    w.command(2.0, 100.0);
    ASSERT_TRUE(w.waiting());
    for (unsigned k = 1; k <= 6; ++k) EXPECT_FALSE(w.frame(k, 100.0));
    w.give_up();
  }
  w.command(2.0, 100.0);
  EXPECT_FALSE(w.waiting()) << "each such command would cost max_wait_frames";
  EXPECT_EQ(w.measurements(), 0u);
  w.reset();
  w.command(2.0, 100.0);
  EXPECT_TRUE(w.waiting()) << "a new camera is timed again";
}

TEST(DelayWatch, AGiveUpBetweenMeasurementsDoesNotStopTiming) {
  DelayWatchParams p;
  DelayWatch w(p);
  for (unsigned i = 0; i < 2 * p.max_give_ups; ++i) {
    w.command(2.0, 100.0);
    w.give_up();
    run(&w, -2.0, 200.0, means_after(200.0, 80.0, 3, false, 10));
  }
  w.command(2.0, 100.0);
  EXPECT_TRUE(w.waiting());
}

TEST(DelayWatch, CapsTheSettleItAsksFor) {
  DelayWatchParams p;
  p.max_settle_frames = 4;
  DelayWatch w(p);
  run(&w, -2.0, 200.0, means_after(200.0, 80.0, 12, false, 20));
  EXPECT_EQ(w.needed_settle(), 4u);
}

TEST(DelayWatch, DefaultsAreValidAndBrokenOnesAreNot) {
  EXPECT_TRUE(DelayWatchParams{}.valid());
  DelayWatchParams p;
  p.stable_log2 = p.moved_log2;
  EXPECT_FALSE(p.valid());
  p = DelayWatchParams{};
  p.min_mean = std::nan("");
  EXPECT_FALSE(p.valid());
  p = DelayWatchParams{};
  p.max_give_ups = 0;
  EXPECT_FALSE(p.valid());
}

}  // namespace
