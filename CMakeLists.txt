cmake_minimum_required(VERSION 3.25)
project(nscd VERSION 0.1.0 LANGUAGES C CXX)

# nscd: non-smooth contact dynamics for granular materials.
# Layering (never upward): formulation <- solvers <- contact <- experiments.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(NSCD_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(NSCD_BUILD_TESTS "Build the Catch2 test suite" ON)
# libFuzzer target on the FCLIB reader (tests/fuzz; scripts/fuzz builds and runs it).
option(NSCD_FUZZ "Build the libFuzzer target fuzz_fclib_reader (clang only)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(NscdDependencies)

# Warnings for our own targets only.
add_library(nscd_warnings INTERFACE)
target_compile_options(nscd_warnings INTERFACE -Wall -Wextra -Wno-unused-parameter)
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
add_subdirectory(experiments)

if(NSCD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NSCD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
