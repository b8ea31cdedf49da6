# ---- gaze predictor training (engineer "predictor") ----
# test_train: data, sampler, cache (fast); test_train_trainer: the same binary's Trainer.* tests
# (loss decreases, resume equality), ~10-20 s on a quiet 2-core machine.
gp_add_gtest(NAME test_train SOURCES test_train.cpp LIBS gp_train LABELS unit model)
set_property(TEST test_train APPEND PROPERTY ENVIRONMENT "GTEST_FILTER=-Trainer.*:TrainerGpu.*")
add_test(NAME test_train_trainer COMMAND test_train --gtest_filter=Trainer.*)
set_tests_properties(test_train_trainer PROPERTIES LABELS "model" TIMEOUT 600
  ENVIRONMENT "GP_BIN_DIR=${CMAKE_BINARY_DIR}/bin;GP_PYTHON=${GP_PYTHON}")
gp_gtest_properties(test_train_trainer)
gp_add_pytest(NAME train_cli SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_train_cli.py LABELS unit)
gp_add_pytest(NAME train_e2e SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_train_e2e.py LABELS slow)
# ~3 min on a busy 2-core machine (sim, two tiny trainings, two evals): slow; the format contract
# between sweep-sigma and report is also checked fast in tests/analysis/test_sweep_table.cpp.
gp_add_pytest(NAME train_sweep_report SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_sweep_report.py LABELS slow TIMEOUT 900)
# SIGKILL at three points, then --resume gives the uninterrupted run's weights (~3 min): slow.
gp_add_pytest(NAME train_kill_resume SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_kill_train.py LABELS slow TIMEOUT 1200)
# A few CUDA training steps decrease the loss (label gpu; skipped without a device).
add_test(NAME test_train_gpu COMMAND test_train --gtest_filter=TrainerGpu.*)
set_tests_properties(test_train_gpu PROPERTIES LABELS "gpu" TIMEOUT 600
  ENVIRONMENT "GP_BIN_DIR=${CMAKE_BINARY_DIR}/bin;GP_PYTHON=${GP_PYTHON}")
gp_gtest_properties(test_train_gpu)
gp_add_pytest(NAME train_features_shards SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_features_shards.py LABELS unit)
