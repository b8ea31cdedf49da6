cmake_minimum_required(VERSION 3.24)
project(gazeprompt VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# ccache (scripts/setup.sh installs it; cache under the machine-level cache dir) makes CI's
# fresh clone cheap to rebuild on a machine that built the project before.
find_program(GP_CCACHE ccache)
# The sloppiness lets ccache cache the units that use the libtorch precompiled header
# (cmake/TorchPch.cmake; ccache's manual, "Precompiled headers").
if(GP_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env
    CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime ${GP_CCACHE})
endif()

option(GP_WERROR "Treat warnings as errors" OFF)
option(GP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(GP_BUILD_TESTS "Build the test suite" ON)
set(GP_VENV "" CACHE PATH "Python environment made by scripts/setup.sh (torch, pyarrow, peers)")
set(GP_VENV_LEROBOT03 "" CACHE PATH "Python environment with lerobot 0.3.2 made by scripts/setup.sh (v2.1 interop tests)")
set(GP_VENV_DATATROVE "" CACHE PATH "Python environment with datatrove made by scripts/setup.sh (scale-out pipeline test)")

include(cmake/Warnings.cmake)
include(cmake/Dependencies.cmake)
include(cmake/Version.cmake)
include(cmake/TorchPch.cmake)

if(GP_BUILD_TESTS)
  enable_testing()
  include(cmake/Testing.cmake)
endif()

# Modules in dependency order (ARCHITECTURE.md); each is a library target gp_<module>.
foreach(module core io model train runtime serve sim prompt analysis policy closedloop app)
  if(EXISTS ${CMAKE_SOURCE_DIR}/src/${module}/CMakeLists.txt)
    add_subdirectory(src/${module})
    if(GP_BUILD_TESTS AND EXISTS ${CMAKE_SOURCE_DIR}/tests/${module}/CMakeLists.txt)
      add_subdirectory(tests/${module})
    endif()
  endif()
endforeach()
add_subdirectory(python)
add_subdirectory(bench)
add_subdirectory(src/cli)
add_subdirectory(fuzz)
if(GP_BUILD_TESTS)
  add_subdirectory(tests)
endif()
# Last: it looks at every target defined above.
gp_torch_pch_apply()
