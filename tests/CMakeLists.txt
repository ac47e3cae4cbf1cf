# Catch2 tests mirror the source tree: one executable per layer, driven by ctest.
include(Catch)
add_library(nscd_catch_main STATIC catch_main.cpp)
target_link_libraries(nscd_catch_main PUBLIC Catch2::Catch2)
set(NSCD_TEST_PROBLEMS ${PROJECT_SOURCE_DIR}/data/fclib)
target_compile_definitions(nscd_catch_main PUBLIC
  NSCD_FCLIB_PROBLEMS="${NSCD_TEST_PROBLEMS}")

foreach(layer formulation solvers contact experiments)
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/*.cpp)
  if(sources)
    add_executable(test_${layer} ${sources})
    target_include_directories(test_${layer} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    # Each layer's tests link that layer only (and what it stands on).
    target_link_libraries(test_${layer} PRIVATE nscd_catch_main nscd_${layer} nscd_problem_zoo nscd_fclib nscd_warnings
                          nscd_hdf5 nscd_suitesparse)
    target_compile_definitions(test_${layer} PRIVATE NSCD_BINARY_DIR="${PROJECT_BINARY_DIR}"
                               NSCD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    if(layer STREQUAL "experiments")
      add_dependencies(test_${layer} nscd)
      target_compile_definitions(test_${layer} PRIVATE NSCD_MPIEXEC="${NSCD_MPIEXEC}")
    endif()
    catch_discover_tests(test_${layer} TEST_PREFIX "${layer}: "
                         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  endif()
endforeach()

# The package: install into a temporary prefix, then build examples/ against it as a
# separate CMake project (find_package(nscd CONFIG REQUIRED)), once with the default
# flags and once with -march=native, and run its tests (tests/package.cmake).
if(NSCD_INSTALL AND NOT NSCD_SANITIZE AND NOT NSCD_FUZZ)
  set(prefix ${PROJECT_BINARY_DIR}/package-test/prefix)
  add_test(NAME "package: install"
           COMMAND ${CMAKE_COMMAND} -DACTION=install -DBUILD_DIR=${PROJECT_BINARY_DIR} -DPREFIX=${prefix}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/package.cmake)
  set_tests_properties("package: install" PROPERTIES FIXTURES_SETUP nscd_installed)
  foreach(flavour default native)
    set(flags "")
    if(flavour STREQUAL "native")
      set(flags "-march=native")
    endif()
    add_test(NAME "package: examples (${flavour} flags)"
             COMMAND ${CMAKE_COMMAND} -DACTION=examples -DPREFIX=${prefix} "-DFLAGS=${flags}"
                     -DSOURCE_DIR=${PROJECT_SOURCE_DIR}/examples
                     -DBUILD_DIR=${PROJECT_BINARY_DIR}/package-test/examples-${flavour}
                     -DPROBLEM=${NSCD_TEST_PROBLEMS}/Capsules-i125-1213.hdf5
                     -DCXX=${CMAKE_CXX_COMPILER}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/package.cmake)
    set_tests_properties("package: examples (${flavour} flags)" PROPERTIES FIXTURES_REQUIRED nscd_installed
                         RESOURCE_LOCK nscd_examples_build)
  endforeach()
endif()

# The Python module: pytest (Debian's python3-pytest) on tests/python with the module
# from the build tree; the tests compare with the CLI on the shared problems.
if(NSCD_BUILD_PYTHON)
  add_test(NAME "python: pytest"
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties("python: pytest" PROPERTIES ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;NSCD_CLI=$<TARGET_FILE:nscd>;NSCD_PROBLEMS=${NSCD_TEST_PROBLEMS}")
endif()
