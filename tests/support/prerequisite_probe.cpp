// A GoogleTest binary for test_prerequisite.cpp (not a CTest test itself): one case passes, one
// lacks its prerequisite (GP_REQUIRE), and one fails when GP_PROBE_FAIL=1.
#include <gtest/gtest.h>

#include <cstdlib>

#include "support/prerequisite.h"

TEST(Probe, Passes) { EXPECT_EQ(1 + 1, 2); }

TEST(Probe, MissingPrerequisite) { GP_REQUIRE(false, "the probe's deliberately absent tool"); }

TEST(Probe, FailsWhenAsked) { EXPECT_EQ(std::getenv("GP_PROBE_FAIL"), nullptr) << "GP_PROBE_FAIL is set"; }
