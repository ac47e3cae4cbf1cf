# formulation: problem types, Delassus assembly, reformulations, error (nscd::core),
# and FCLIB I/O on HDF5 (nscd_fclib: nscd::fclib).
file(GLOB NSCD_FORMULATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER NSCD_FORMULATION_SOURCES EXCLUDE REGEX ".*/fclib\\.cpp$")
add_library(nscd_formulation ${NSCD_FORMULATION_SOURCES})
nscd_library(nscd_formulation formulation)
target_link_libraries(nscd_formulation
  PUBLIC Eigen3::Eigen
  PRIVATE nscd_suitesparse OpenMP::OpenMP_CXX)
nscd_public_headers(formulation problem.hpp error.hpp delassus.hpp lcp.hpp block_matrix.hpp cone.hpp)

add_library(nscd_fclib fclib.cpp)
nscd_library(nscd_fclib fclib)
target_link_libraries(nscd_fclib
  PUBLIC nscd_formulation
  PRIVATE nscd_hdf5)
nscd_public_headers(formulation fclib.hpp)

# The problem zoo (zoo/): synthetic local problems for nscd stress, the kernel benchmark
# and the tests; built on nscd_formulation only, not installed.
if(NSCD_BUILD_CLI OR NSCD_BUILD_TESTS)
  add_library(nscd_problem_zoo STATIC zoo/granular_lattice.cpp zoo/hard_cases.cpp zoo/random.cpp)
  target_link_libraries(nscd_problem_zoo PUBLIC nscd_formulation PRIVATE nscd_warnings)
endif()
