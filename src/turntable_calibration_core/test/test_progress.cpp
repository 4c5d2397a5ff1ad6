// The console progress rule (progress.h): a terminal redraws often; a log gets a line per stage,
// at most one per 5 s after 10 % more progress, and the final line once.
#include "turntable_calibration_core/progress.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

using namespace turntable_calibration;

namespace {

// Every update of a stage of `total` steps, one each `dt` seconds: how many were printed.
int printed(bool terminal, size_t total, double dt) {
  ProgressThrottle t(terminal);
  int n = 0;
  for (size_t k = 0; k <= total; ++k) n += t.due(k, total, k * dt);
  return n;
}

}  // namespace

TEST(ProgressThrottle, ALogGetsTheStartAtMostOneLinePer5sAnd10PercentAndTheEnd) {
  // 3,300 updates over 33 minutes (the main job's sweep, one update per 0.6 s): start, one line per
  // 10 % (each > 5 s apart), end.
  EXPECT_EQ(printed(false, 3300, 0.6), 11);
  // A fast stage (1000 updates in 1 s): the start and the end only.
  EXPECT_EQ(printed(false, 1000, 0.001), 2);
  // A slow stage of few steps (10 steps of 60 s): every step is 10 % and 60 s apart.
  EXPECT_EQ(printed(false, 10, 60.0), 11);
  // 5 s apart but only 1 % each: one line per 10 %.
  EXPECT_EQ(printed(false, 100, 5.0), 11);
  // Never more than one line per 5 s in between, whatever the steps.
  ProgressThrottle t(false);
  ASSERT_TRUE(t.due(0, 1000, 0.0));
  double last = 0.0;
  for (int k = 1; k < 1000; ++k) {
    const double s = 0.37 * k;
    if (t.due(k, 1000, s)) {
      EXPECT_GE(s - last, 5.0) << k;
      last = s;
    }
  }
}

TEST(ProgressThrottle, TheFinalLineIsPrintedOnceAndATerminalRedrawsEvery200ms) {
  ProgressThrottle t(false);
  EXPECT_TRUE(t.due(0, 10, 0.0));
  EXPECT_FALSE(t.due(1, 10, 0.1));
  EXPECT_TRUE(t.due(10, 10, 0.2));   // the end, however soon
  EXPECT_FALSE(t.due(10, 10, 30.0)); // once
  ProgressThrottle z(false);
  EXPECT_TRUE(z.due(0, 0, 0.0));     // an empty stage is its own end
  // A terminal: at most every 0.2 s, and the end.
  EXPECT_EQ(printed(true, 10, 0.25), 11);      // every update 0.25 s apart
  const int fast = printed(true, 100, 0.01);   // 1 s of updates: about every 0.2 s, and the end
  EXPECT_GE(fast, 5);
  EXPECT_LE(fast, 7);
}

TEST(ProgressBar, OnAFileWritesTheStartAndTheFinalLineWithItsNote) {
  FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  {
    ProgressBar bar("solving", 50, f);
    for (size_t k = 0; k <= 50; ++k) bar.update(k, "cost 1");
    bar.finish("50 iterations");
  }
  std::rewind(f);
  std::string text;
  char buf[256];
  while (std::fgets(buf, sizeof(buf), f)) text += buf;
  std::fclose(f);
  EXPECT_EQ(text.find('\r'), std::string::npos) << text;
  int lines = 0;
  for (char c : text) lines += c == '\n';
  EXPECT_EQ(lines, 2) << text;
  EXPECT_NE(text.find("solving [------------------------------] 0/50"), std::string::npos) << text;
  EXPECT_NE(text.find("solving [##############################] 50/50"), std::string::npos) << text;
  EXPECT_NE(text.find("| 50 iterations\n"), std::string::npos) << text;
}
