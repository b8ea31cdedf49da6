# gp_sim: the synthetic GazeMani-style task suite (scene rendering, scripted operator, gaze
# model) and its LeRobot writer. The writer part needs gp_io; without it only the generator
# is built.
file(GLOB GP_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(NOT TARGET gp_io)
  list(REMOVE_ITEM GP_SIM_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/suite.cpp)
endif()
add_library(gp_sim STATIC ${GP_SIM_SOURCES})
target_include_directories(gp_sim PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(gp_sim PUBLIC gp_core nlohmann_json::nlohmann_json PRIVATE gp_warnings)
if(TARGET gp_io)
  target_link_libraries(gp_sim PUBLIC gp_io)
  target_compile_definitions(gp_sim PUBLIC GP_SIM_HAVE_IO=1)
endif()
