# Third-party dependencies. Debian packages through find_package/pkg-config; libtorch and
# Arrow/Parquet from the Python environment that scripts/setup.sh makes (GP_VENV).
find_package(Threads REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)

# `pip install .` (scikit-build-core, pyproject.toml): the interpreter pip runs is the one whose
# torch and pyarrow the Python package links (python/CMakeLists.txt), wherever they are installed;
# pyarrow's unversioned library links (which the link needs) are made as pyarrow documents. Recomputed
# at every configure: a kept build-pip/ may have been configured by another environment.
set(GP_SKBUILD_TORCH_DIR "")
set(GP_SKBUILD_ARROW_DIR "")
if(SKBUILD)
  execute_process(
    COMMAND ${Python_EXECUTABLE} -c
            "import os, sys, torch, pyarrow; pyarrow.create_library_symlinks(); print(sys.prefix); print(os.path.dirname(torch.__file__)); print(os.path.dirname(pyarrow.__file__))"
    OUTPUT_VARIABLE gp_skbuild OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
  string(REPLACE "\n" ";" gp_skbuild "${gp_skbuild}")
  list(GET gp_skbuild 0 gp_prefix)
  list(GET gp_skbuild 1 GP_SKBUILD_TORCH_DIR)
  list(GET gp_skbuild 2 GP_SKBUILD_ARROW_DIR)
  set(GP_VENV ${gp_prefix} CACHE PATH "" FORCE)
endif()
if(GP_VENV STREQUAL "" AND DEFINED ENV{GAZEPROMPT_VENV})
  set(GP_VENV $ENV{GAZEPROMPT_VENV} CACHE PATH "" FORCE)
endif()
set(GP_PYTHON "")
if(NOT GP_VENV STREQUAL "")
  set(GP_PYTHON ${GP_VENV}/bin/python)
  if(NOT EXISTS ${GP_PYTHON})
    message(FATAL_ERROR "GP_VENV=${GP_VENV} has no bin/python; run scripts/setup.sh")
  endif()
  file(GLOB GP_SITE_PACKAGES LIST_DIRECTORIES true ${GP_VENV}/lib/python3*/site-packages)
endif()
# Side environments' interpreters (scripts/setup.sh): lerobot 0.3.2's, which the v2.1 interop
# tests call (GP_PYTHON_LEROBOT03 in their env), and datatrove's, which runs the scale-out
# pipeline test (GP_PYTHON_DATATROVE). Each from -DGP_VENV_<NAME> or $GAZEPROMPT_VENV_<NAME>.
foreach(side LEROBOT03 DATATROVE)
  set(GP_PYTHON_${side} "")
  if(GP_VENV_${side} STREQUAL "" AND DEFINED ENV{GAZEPROMPT_VENV_${side}})
    set(GP_VENV_${side} $ENV{GAZEPROMPT_VENV_${side}} CACHE PATH "" FORCE)
  endif()
  if(NOT GP_VENV_${side} STREQUAL "")
    set(GP_PYTHON_${side} ${GP_VENV_${side}}/bin/python)
    if(NOT EXISTS ${GP_PYTHON_${side}})
      message(FATAL_ERROR "GP_VENV_${side}=${GP_VENV_${side}} has no bin/python; run scripts/setup.sh")
    endif()
  endif()
endforeach()

# libtorch (from the torch wheel), imported by hand: TorchConfig.cmake insists on configuring
# CUDA (nvcc, GPU arch detection) even though building against libtorch needs none of it.
# libtorch_cuda is linked with --no-as-needed when present so CUDA devices register at start-up.
if(GP_SKBUILD_TORCH_DIR)
  set(GP_TORCH_DIR ${GP_SKBUILD_TORCH_DIR})
elseif(GP_SITE_PACKAGES AND EXISTS ${GP_SITE_PACKAGES}/torch/include/torch/script.h)
  set(GP_TORCH_DIR ${GP_SITE_PACKAGES}/torch)
elseif(DEFINED ENV{GP_TORCH_DIR})
  set(GP_TORCH_DIR $ENV{GP_TORCH_DIR})
endif()
if(GP_TORCH_DIR)
  set(GP_TORCH_LIB_DIR ${GP_TORCH_DIR}/lib)
  find_library(GP_TORCH_LIB torch PATHS ${GP_TORCH_LIB_DIR} NO_DEFAULT_PATH REQUIRED)
  find_library(GP_TORCH_CPU_LIB torch_cpu PATHS ${GP_TORCH_LIB_DIR} NO_DEFAULT_PATH REQUIRED)
  find_library(GP_C10_LIB c10 PATHS ${GP_TORCH_LIB_DIR} NO_DEFAULT_PATH REQUIRED)
  find_library(GP_TORCH_CUDA_LIB torch_cuda PATHS ${GP_TORCH_LIB_DIR} NO_DEFAULT_PATH)
  find_library(GP_C10_CUDA_LIB c10_cuda PATHS ${GP_TORCH_LIB_DIR} NO_DEFAULT_PATH)
  add_library(gp_torch INTERFACE)
  target_include_directories(gp_torch SYSTEM INTERFACE ${GP_TORCH_DIR}/include
    ${GP_TORCH_DIR}/include/torch/csrc/api/include)
  target_link_libraries(gp_torch INTERFACE ${GP_TORCH_LIB} ${GP_TORCH_CPU_LIB} ${GP_C10_LIB})
  if(GP_TORCH_CUDA_LIB AND GP_C10_CUDA_LIB)
    target_link_libraries(gp_torch INTERFACE "-Wl,--no-as-needed" ${GP_TORCH_CUDA_LIB} ${GP_C10_CUDA_LIB}
      "-Wl,--as-needed")
    target_compile_definitions(gp_torch INTERFACE GP_TORCH_HAS_CUDA=1)
  endif()
  # libtorch.so exports its own copies of std::filesystem symbols, which crash when called from
  # our code (seen in remove_all); with libstdc++ first in DT_NEEDED every binary that links
  # libtorch resolves them to libstdc++.
  target_link_options(gp_torch INTERFACE "LINKER:--push-state,--no-as-needed" "-lstdc++" "LINKER:--pop-state")
  list(APPEND CMAKE_BUILD_RPATH ${GP_TORCH_LIB_DIR})
  set(Torch_FOUND ON)
endif()

# Arrow + Parquet C++ (from the pyarrow wheel; it ships no CMake config).
if(GP_SKBUILD_ARROW_DIR)
  set(GP_ARROW_DIR ${GP_SKBUILD_ARROW_DIR})
elseif(GP_SITE_PACKAGES AND EXISTS ${GP_SITE_PACKAGES}/pyarrow/include/arrow/api.h)
  set(GP_ARROW_DIR ${GP_SITE_PACKAGES}/pyarrow)
endif()
if(GP_ARROW_DIR)
  find_library(GP_ARROW_LIB arrow PATHS ${GP_ARROW_DIR} NO_DEFAULT_PATH REQUIRED)
  find_library(GP_PARQUET_LIB parquet PATHS ${GP_ARROW_DIR} NO_DEFAULT_PATH REQUIRED)
  add_library(gp_arrow INTERFACE)
  target_include_directories(gp_arrow SYSTEM INTERFACE ${GP_ARROW_DIR}/include)
  target_link_libraries(gp_arrow INTERFACE ${GP_PARQUET_LIB} ${GP_ARROW_LIB})
  list(APPEND CMAKE_BUILD_RPATH ${GP_ARROW_DIR})
  set(GP_HAVE_ARROW ON)
endif()

pkg_check_modules(FFMPEG IMPORTED_TARGET libavformat libavcodec libavutil libswscale)
find_package(Boost 1.74 QUIET)
find_package(msgpack-cxx QUIET)
find_package(GTest QUIET)
find_package(benchmark QUIET)
