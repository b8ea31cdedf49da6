# --- analysis: statistics (src/core/stats.*) -------------------------------------------
gp_add_gtest(NAME core_stats_test SOURCES test_stats.cpp LIBS gp_core LABELS unit)
# --- end analysis ----------------------------------------------------------------------
