gp_add_gtest(NAME analysis_rollouts_test SOURCES test_rollouts.cpp LIBS gp_analysis LABELS unit)
gp_add_gtest(NAME analysis_anticipation_test SOURCES test_anticipation.cpp LIBS gp_analysis LABELS unit)
