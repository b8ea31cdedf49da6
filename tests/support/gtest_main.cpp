// main() of every GoogleTest binary (gp_add_gtest). Besides GoogleTest's own output it prints
// one line when cases were skipped and none failed:
//   gazeprompt-gtest: N skipped, 0 failed
// which is the line CTest's SKIP_REGULAR_EXPRESSION matches (cmake/Testing.cmake). CTest lets a
// skip match override a non-zero exit, so the marker must never appear when a case failed;
// GoogleTest's own "[  SKIPPED ]" lines would.
#include <gtest/gtest.h>

#include <cstdio>

namespace {

class SkipMarker : public ::testing::EmptyTestEventListener {
  void OnTestProgramEnd(const ::testing::UnitTest& unit) override {
    if (unit.skipped_test_count() > 0 && unit.failed_test_count() == 0 &&
        unit.ad_hoc_test_result().Passed()) {
      std::printf("gazeprompt-gtest: %d skipped, 0 failed\n", unit.skipped_test_count());
      std::fflush(stdout);
    }
  }
};

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ::testing::UnitTest::GetInstance()->listeners().Append(new SkipMarker);
  return RUN_ALL_TESTS();
}
