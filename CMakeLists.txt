cmake_minimum_required(VERSION 3.25)
project(tdm VERSION 0.13.0 LANGUAGES C CXX)
add_compile_definitions(TDM_VERSION="${PROJECT_VERSION}")

# options
option(TDM_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
# The baseline ISA of everything but the per-ISA kernels. "portable" (the default) is
# x86-64-v2 on x86-64 (any x86-64 CPU since 2009) and the compiler's default elsewhere: the
# binaries run on every machine of their architecture, and the GEMM and bf16 kernels for AVX2
# and AVX-512 are compiled in anyway and chosen at run time (common/gemm.h). "x86-64-v3"
# (Haswell and later: AVX2, FMA) lets Eigen's own code use AVX2 too; "native" is -march=native
# (fastest on the build machine, may die with SIGILL on another CPU).
set(TDM_ISA "portable" CACHE STRING "Baseline ISA: portable, x86-64-v3 or native")
set_property(CACHE TDM_ISA PROPERTY STRINGS portable x86-64-v3 native)
option(TDM_BUILD_TESTS "Build the test suite" ON)
option(TDM_BUILD_BENCH "Build the benchmarks" ON)
option(TDM_BUILD_PYTHON "Build the Python package tdm (pybind11)" ON)

include(GNUInstallDirs)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# the static libraries go into the Python extension (a shared object) too
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# warnings apply to our targets only (added per target through tdm_warnings)
add_library(tdm_warnings INTERFACE)
target_compile_options(tdm_warnings INTERFACE -Wall -Wextra -Wpedantic)
# GCC 12 reports a false maybe-uninitialized inside avx512fintrin.h when Eigen inlines its
# AVX-512 kernels into our code; the warning points into a system header, not at our code.
target_compile_options(tdm_warnings INTERFACE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
if(TDM_WERROR)
  target_compile_options(tdm_warnings INTERFACE -Werror)
endif()
set(TDM_X86 OFF)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(TDM_X86 ON)
endif()
if(TDM_ISA STREQUAL "native")
  add_compile_options(-march=native)
elseif(TDM_ISA STREQUAL "x86-64-v3")
  if(NOT TDM_X86)
    message(FATAL_ERROR "TDM_ISA=x86-64-v3 needs an x86-64 target (this is ${CMAKE_SYSTEM_PROCESSOR})")
  endif()
  add_compile_options(-march=x86-64-v3)
elseif(TDM_ISA STREQUAL "portable")
  if(TDM_X86)
    add_compile_options(-march=x86-64-v2)
  endif()
else()
  message(FATAL_ERROR "TDM_ISA=${TDM_ISA} (expected portable, x86-64-v3 or native)")
endif()
# flags of the per-ISA kernel files (common/gemm_kernels.h, planner/bf16_gemm_kernel.h)
set(TDM_AVX2_FLAGS -mavx2 -mfma)
set(TDM_AVX512_FLAGS -mavx512f -mavx512vl -mavx512bw -mavx512dq -mfma)
set(TDM_AVX512BF16_FLAGS ${TDM_AVX512_FLAGS} -mavx512bf16)
# no errno from math calls: lets sqrt and friends vectorise (we never read errno)
add_compile_options(-fno-math-errno)
# Eigen runs single-threaded GEMMs; we choose what the second core does ourselves.
add_compile_definitions(EIGEN_DONT_PARALLELIZE)
# Eigen's GEMM packs its operand blocks into buffers it allocates per product; above
# 128 KB (the default limit) that is a malloc, which glibc serves with mmap/munmap, so
# every 300x300 product paid page faults (~30% of an update in the kernel). Blocks at our
# shapes stay under 1 MB, so they go on the stack (threads have 8 MB stacks).
add_compile_definitions(EIGEN_STACK_ALLOCATION_LIMIT=1048576)

# dependencies: all from Debian 12 packages
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(Protobuf REQUIRED)
find_package(mujoco REQUIRED)
find_package(OpenGL REQUIRED COMPONENTS EGL)  # offscreen rendering (actor/mujoco/renderer.h)
find_package(Threads REQUIRED)
find_program(LCM_GEN lcm-gen REQUIRED)
find_library(LCM_LIBRARY lcm REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
# libmujoco-dev 2.2.2 names /usr/include/libqhull_r without depending on libqhull-dev
if(NOT EXISTS /usr/include/libqhull_r)
  set_property(TARGET mujoco::mujoco PROPERTY INTERFACE_INCLUDE_DIRECTORIES /usr/include)
endif()

add_subdirectory(common)
add_subdirectory(common/proto)
add_subdirectory(lcmtypes)
add_subdirectory(learner)
add_subdirectory(actor)
add_subdirectory(actor/mujoco)
add_subdirectory(actor/hardware)
add_subdirectory(actor/node)
add_subdirectory(planner)
add_subdirectory(learner/run)
add_subdirectory(learner/node)
add_subdirectory(planner/node)
add_subdirectory(apps)

# install rules, the exported CMake package (find_package(tdm)) and the Debian package (cpack)
include(cmake/TdmInstall.cmake)

if(TDM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(TDM_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

if(TDM_BUILD_PYTHON)
  # Debian's interpreter, whatever else is first on PATH (pyenv, conda): the one the package is for
  if(EXISTS /usr/bin/python3 AND NOT DEFINED Python_EXECUTABLE)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  set(PYBIND11_FINDPYTHON ON)
  find_package(Python 3 COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG)
  if(Python_FOUND AND pybind11_FOUND)
    add_subdirectory(python)
  else()
    message(STATUS "tdm: skipping the Python package: install pybind11-dev and python3-dev")
  endif()
endif()
