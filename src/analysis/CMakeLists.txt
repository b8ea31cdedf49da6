# gp_analysis: the paper's analyses (rollout statistics, anticipation timing, attention-map
# divergence) and the self-contained HTML report.
file(GLOB GP_ANALYSIS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gp_analysis STATIC ${GP_ANALYSIS_SOURCES})
target_include_directories(gp_analysis PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(gp_analysis PUBLIC gp_core gp_io gp_json nlohmann_json::nlohmann_json PRIVATE gp_warnings)
