# nscd's examples: a separate CMake project that uses an installed nscd.
#
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=/path/to/prefix
#   cmake --build build-examples && ctest --test-dir build-examples
#
# NSCD_EXAMPLE_PROBLEM names the FCLIB file the solve_fclib test solves (no such test
# without it; the project's package test passes data/fclib/Capsules-i125-1213.hdf5).
cmake_minimum_required(VERSION 3.25)
project(nscd_examples LANGUAGES CXX)

find_package(nscd 0.1 CONFIG REQUIRED COMPONENTS core fclib engine OPTIONAL_COMPONENTS nlopt)

# Solve an FCLIB file with every backend that takes it: those of nscd::core, and the
# nlopt backend (2D problems) where the package has it.
add_executable(solve_fclib solve_fclib.cpp)
target_link_libraries(solve_fclib PRIVATE nscd::core nscd::fclib)
if(TARGET nscd::nlopt)
  target_link_libraries(solve_fclib PRIVATE nscd::nlopt)
endif()

# Build a problem from Eigen matrices (a box on the floor), solve it, then re-solve
# it with a new q from one reusable solver object.
add_executable(box_on_floor box_on_floor.cpp)
target_link_libraries(box_on_floor PRIVATE nscd::core)

# Drop a few disks in a box with the engine and let them settle.
add_executable(drop_in_box drop_in_box.cpp)
target_link_libraries(drop_in_box PRIVATE nscd::engine)

enable_testing()
set(NSCD_EXAMPLE_PROBLEM "" CACHE FILEPATH "FCLIB file for the solve_fclib test")
if(NSCD_EXAMPLE_PROBLEM)
  add_test(NAME solve_fclib COMMAND solve_fclib ${NSCD_EXAMPLE_PROBLEM})
endif()
add_test(NAME box_on_floor COMMAND box_on_floor)
add_test(NAME drop_in_box COMMAND drop_in_box)
