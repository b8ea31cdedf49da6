gp_add_gtest(NAME analysis_rollouts_test SOURCES test_rollouts.cpp LIBS gp_analysis LABELS unit)
