# ---- gaze predictor training (engineer "predictor") ----
gp_add_gtest(NAME test_train SOURCES test_train.cpp LIBS gp_train LABELS unit model)
gp_add_pytest(NAME train_cli SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_train_cli.py LABELS unit)
gp_add_pytest(NAME train_e2e SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/test_train_e2e.py LABELS slow)
