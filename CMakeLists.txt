cmake_minimum_required(VERSION 3.25)
project(nscd VERSION 0.1.0 LANGUAGES C CXX)

# nscd: non-smooth contact dynamics for granular materials.
# Layering (never upward): formulation <- solvers <- contact <- experiments.
#
# Used as a library: `find_package(nscd CONFIG REQUIRED)` on an installed tree, or
# add_subdirectory / FetchContent, then link nscd::core (problems, Delassus assembly,
# error, the backends that need only Eigen and SuiteSparse), nscd::nlopt (the nlopt
# backend, which needs NLopt), nscd::fclib (FCLIB HDF5 files) and nscd::engine (the 2D
# time-stepping engine). As a subproject the tests, the CLI, the Python module and
# the fuzz targets are off unless asked for, and the build type is left alone.

if(PROJECT_IS_TOP_LEVEL)
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
endif()

option(NSCD_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(NSCD_BUILD_TESTS "Build the Catch2 test suite (needs the CLI)" ${PROJECT_IS_TOP_LEVEL})
option(NSCD_BUILD_CLI "Build the nscd command-line tool, its experiments and benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(NSCD_BUILD_PYTHON "Build the Python module nscd (pybind11)" ${PROJECT_IS_TOP_LEVEL})
option(NSCD_WITH_NLOPT "Build the nlopt backend, the library nscd::nlopt (needs NLopt)" ON)
option(NSCD_INSTALL "Generate the install rules and the CMake package" ${PROJECT_IS_TOP_LEVEL})
# libFuzzer target on the FCLIB reader (tests/fuzz; scripts/fuzz builds and runs it).
option(NSCD_FUZZ "Build the libFuzzer target fuzz_fclib_reader (clang only)" OFF)
if(NSCD_BUILD_TESTS OR NSCD_BUILD_PYTHON)
  set(NSCD_BUILD_CLI ON)  # the tests run the CLI, the Python tests compare with it
endif()

# Every target of ours is position independent (the static archives can go into a
# shared library or a Python extension) and exports only what the public headers
# declare (BUILD_SHARED_LIBS: shared libraries with hidden visibility).
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)
# Static build: binaries get their install RPATH (the link directories outside the
# build tree, e.g. HDF5's) when linked, so `cmake --install` copies them unchanged.
# Shared build: the build tree's RPATH, replaced by $ORIGIN/../lib on install.
include(GNUInstallDirs)
if(BUILD_SHARED_LIBS)
  set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
else()
  set(CMAKE_BUILD_WITH_INSTALL_RPATH ON)
endif()
set(CMAKE_INSTALL_RPATH_USE_LINK_PATH ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(NscdDependencies)
include(NscdPackage)

# Warnings (and build-only flags) for our own targets only: linked by executables,
# copied as private options into the libraries (cmake/NscdPackage.cmake), never exported.
add_library(nscd_warnings INTERFACE)
target_compile_options(nscd_warnings INTERFACE -Wall -Wextra -Wno-unused-parameter)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # With -fPIC, GCC would not inline a default-visibility function into its own
  # translation unit (it could be interposed); nothing of ours is meant to be.
  target_compile_options(nscd_warnings INTERFACE -fno-semantic-interposition)
endif()
if(NSCD_SANITIZE)
  target_compile_options(nscd_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(nscd_warnings INTERFACE -fsanitize=address,undefined)
endif()
if(NSCD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "nscd: NSCD_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++-14), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  # Every target of ours gets libFuzzer's coverage instrumentation (not its main)
  # and the sanitizers; UB stops the run. Only the fuzz target links libFuzzer.
  target_compile_options(nscd_warnings INTERFACE -fsanitize=fuzzer-no-link,address,undefined
                         -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(nscd_warnings INTERFACE -fsanitize=address,undefined)
endif()

add_subdirectory(formulation)
add_subdirectory(solvers)
add_subdirectory(contact)
if(NSCD_BUILD_CLI)
  add_subdirectory(experiments)
endif()
nscd_package()
if(NSCD_BUILD_PYTHON)
  add_subdirectory(python)
endif()

if(NSCD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NSCD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
