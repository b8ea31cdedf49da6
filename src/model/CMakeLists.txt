# gp_model: CLIP towers, CLIP BPE tokenizer, safetensors, checkpoints, image preprocessing,
# (and the gaze predictor head, src/model/predictor*.cpp). Needs libtorch (gp_torch).
if(NOT TARGET gp_torch)
  message(WARNING "libtorch not found: gp_model (CLIP, predictor) is not built")
  return()
endif()
file(GLOB GP_MODEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
find_package(ZLIB REQUIRED)
add_library(gp_model STATIC ${GP_MODEL_SOURCES})
target_include_directories(gp_model PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(gp_model PUBLIC gp_core gp_json gp_torch nlohmann_json::nlohmann_json PRIVATE ZLIB::ZLIB gp_warnings)

# packed_linear.cpp threads its tiles with OpenMP, on the OpenMP runtime libtorch itself uses (its
# bundled libgomp when the wheel ships one), so both share one thread pool.
set_source_files_properties(packed_linear.cpp PROPERTIES COMPILE_OPTIONS -fopenmp)
if(EXISTS ${GP_TORCH_LIB_DIR}/libgomp.so.1)
  target_link_libraries(gp_model PRIVATE ${GP_TORCH_LIB_DIR}/libgomp.so.1)
else()
  find_package(OpenMP REQUIRED COMPONENTS CXX)
  target_link_libraries(gp_model PRIVATE OpenMP::OpenMP_CXX)
endif()
