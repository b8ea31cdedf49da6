# gp_core: the paper's small algorithms; the C++ standard library only.
file(GLOB GP_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gp_core STATIC ${GP_CORE_SOURCES})
target_include_directories(gp_core PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(gp_core PUBLIC Threads::Threads PRIVATE gp_warnings)

# gp_json: the one JSON-file reader/writer (core/json_file.h), header-only.
add_library(gp_json INTERFACE)
target_link_libraries(gp_json INTERFACE gp_core nlohmann_json::nlohmann_json)
