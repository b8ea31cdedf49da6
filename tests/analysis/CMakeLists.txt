gp_add_gtest(NAME analysis_rollouts_test SOURCES test_rollouts.cpp LIBS gp_analysis LABELS unit)
gp_add_gtest(NAME analysis_cues_test SOURCES test_cues.cpp LIBS gp_analysis LABELS unit)
gp_add_gtest(NAME analysis_anticipation_test SOURCES test_anticipation.cpp LIBS gp_analysis LABELS unit)
gp_add_gtest(NAME analysis_report_test SOURCES test_report.cpp report_fixture.cpp LIBS gp_analysis LABELS unit)
if(TARGET gp_io)
  gp_add_gtest(NAME analysis_anticipation_dataset_test SOURCES test_anticipation_dataset.cpp dataset_fixture.cpp
    LIBS gp_analysis gp_io LABELS unit)
endif()
gp_add_gtest(NAME analysis_attention_test SOURCES test_attention.cpp LIBS gp_analysis LABELS unit)
if(TARGET gp_io)
  # Held-out suites (seeds no fitting of the rules used): one in the default suite (h264, ~20 s),
  # one under the slow label with the default av1 codec.
  gp_add_gtest(NAME analysis_anticipation_heldout_test SOURCES test_anticipation_sim.cpp LIBS gp_analysis gp_io
    LABELS unit TIMEOUT 300)
  target_compile_definitions(analysis_anticipation_heldout_test PRIVATE GP_HELDOUT_SEED=2718 GP_HELDOUT_CODEC="h264")
  gp_add_gtest(NAME analysis_anticipation_sim_test SOURCES test_anticipation_sim.cpp LIBS gp_analysis gp_io
    LABELS slow TIMEOUT 900)
  target_compile_definitions(analysis_anticipation_sim_test PRIVATE GP_HELDOUT_SEED=3141 GP_HELDOUT_CODEC="av1")
endif()
# sweep-sigma's writer (gp_train) feeding the report (this module).
if(TARGET gp_train)
  gp_add_gtest(NAME analysis_sweep_table_test SOURCES test_sweep_table.cpp LIBS gp_analysis gp_train LABELS unit)
endif()
