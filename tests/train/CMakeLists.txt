gp_add_gtest(NAME test_train SOURCES test_train.cpp LIBS gp_train LABELS unit model)
