# --- analysis: statistics (src/core/stats.*) -------------------------------------------
gp_add_gtest(NAME core_stats_test SOURCES test_stats.cpp LIBS gp_core LABELS unit)
# --- end analysis ----------------------------------------------------------------------
# ---- engineer "register": gaze-registration geometry and the RTS smoother ----
gp_add_gtest(NAME core_test_geometry SOURCES test_geometry.cpp LIBS gp_core LABELS unit)
gp_add_gtest(NAME core_test_smoother SOURCES test_smoother.cpp LIBS gp_core LABELS unit)
# ---- end "register" ----
