gp_add_gtest(NAME analysis_rollouts_test SOURCES test_rollouts.cpp LIBS gp_analysis LABELS unit)
gp_add_gtest(NAME analysis_anticipation_test SOURCES test_anticipation.cpp LIBS gp_analysis LABELS unit)
gp_add_gtest(NAME analysis_report_test SOURCES test_report.cpp report_fixture.cpp LIBS gp_analysis LABELS unit)
if(TARGET gp_io)
  gp_add_gtest(NAME analysis_anticipation_dataset_test SOURCES test_anticipation_dataset.cpp dataset_fixture.cpp
    LIBS gp_analysis gp_io LABELS unit)
endif()
