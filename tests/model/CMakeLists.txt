# ---- gaze predictor head (engineer "predictor") ----
gp_add_gtest(NAME test_predictor SOURCES test_predictor.cpp LIBS gp_model LABELS unit model)
