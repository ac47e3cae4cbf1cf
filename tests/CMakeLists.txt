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
    if(TARGET nscd_nlopt AND NOT layer STREQUAL "formulation")
      target_link_libraries(test_${layer} PRIVATE nscd_nlopt)  # the registry with every backend
    endif()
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
# flags and once with -march=native, and run its tests; the registry from a program
# that links nscd::core alone (no NLopt) and one that links nscd::nlopt (tests/package/);
# and the libraries built as shared libraries (BUILD_SHARED_LIBS), installed, with the
# registry program and the examples built against them (tests/package.cmake).
if(NSCD_INSTALL AND NOT NSCD_SANITIZE AND NOT NSCD_FUZZ)
  set(package_test ${PROJECT_BINARY_DIR}/package-test)
  set(prefix ${package_test}/prefix)
  set(script ${CMAKE_CURRENT_SOURCE_DIR}/package.cmake)
  if(NSCD_WITH_NLOPT)
    set(registry_options "-DNSCD_TEST_NLOPT=ON")
  else()
    set(registry_options "-DNSCD_TEST_NLOPT=OFF")
  endif()
  set(examples_options "-DNSCD_EXAMPLE_PROBLEM=${NSCD_TEST_PROBLEMS}/Capsules-i125-1213.hdf5")
  add_test(NAME "package: install"
           COMMAND ${CMAKE_COMMAND} -DACTION=install -DBUILD_DIR=${PROJECT_BINARY_DIR} -DPREFIX=${prefix} -P ${script})
  set_tests_properties("package: install" PROPERTIES FIXTURES_SETUP nscd_installed)
  foreach(flavour default native)
    set(flags "")
    if(flavour STREQUAL "native")
      set(flags "-march=native")
    endif()
    add_test(NAME "package: examples (${flavour} flags)"
             COMMAND ${CMAKE_COMMAND} -DACTION=consumer -DPREFIX=${prefix} "-DFLAGS=${flags}"
                     -DSOURCE_DIR=${PROJECT_SOURCE_DIR}/examples -DBUILD_DIR=${package_test}/examples-${flavour}
                     "-DOPTIONS=${examples_options}" -DCXX=${CMAKE_CXX_COMPILER} -P ${script})
    set_tests_properties("package: examples (${flavour} flags)" PROPERTIES FIXTURES_REQUIRED nscd_installed
                         RESOURCE_LOCK nscd_examples_build)
  endforeach()
  add_test(NAME "package: registry with nscd::core alone and with nscd::nlopt"
           COMMAND ${CMAKE_COMMAND} -DACTION=consumer -DPREFIX=${prefix}
                   -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/package -DBUILD_DIR=${package_test}/registry
                   "-DOPTIONS=${registry_options}" -DWITHOUT_NLOPT=registry_core -DCXX=${CMAKE_CXX_COMPILER}
                   -P ${script})
  set_tests_properties("package: registry with nscd::core alone and with nscd::nlopt" PROPERTIES
                       FIXTURES_REQUIRED nscd_installed RESOURCE_LOCK nscd_examples_build)

  set(shared_prefix ${package_test}/shared-prefix)
  add_test(NAME "package: shared libraries (build, install)"
           COMMAND ${CMAKE_COMMAND} -DACTION=shared -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                   -DBUILD_DIR=${package_test}/shared-build -DPREFIX=${shared_prefix}
                   -DWITH_NLOPT=${NSCD_WITH_NLOPT} -DCXX=${CMAKE_CXX_COMPILER} -P ${script})
  set_tests_properties("package: shared libraries (build, install)" PROPERTIES
                       FIXTURES_SETUP nscd_shared_installed RESOURCE_LOCK nscd_examples_build)
  add_test(NAME "package: shared libraries (registry)"
           COMMAND ${CMAKE_COMMAND} -DACTION=consumer -DPREFIX=${shared_prefix}
                   -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/package -DBUILD_DIR=${package_test}/shared-registry
                   "-DOPTIONS=${registry_options}" -DWITHOUT_NLOPT=registry_core -DCXX=${CMAKE_CXX_COMPILER}
                   -P ${script})
  add_test(NAME "package: shared libraries (examples)"
           COMMAND ${CMAKE_COMMAND} -DACTION=consumer -DPREFIX=${shared_prefix}
                   -DSOURCE_DIR=${PROJECT_SOURCE_DIR}/examples -DBUILD_DIR=${package_test}/shared-examples
                   "-DOPTIONS=${examples_options}" -DCXX=${CMAKE_CXX_COMPILER} -P ${script})
  set_tests_properties("package: shared libraries (registry)" "package: shared libraries (examples)" PROPERTIES
                       FIXTURES_REQUIRED nscd_shared_installed RESOURCE_LOCK nscd_examples_build)
endif()

# The Python module: pytest (Debian's python3-pytest) on tests/python with the module
# from the build tree; the tests compare with the CLI on the shared problems.
if(NSCD_BUILD_PYTHON)
  add_test(NAME "python: pytest"
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties("python: pytest" PROPERTIES ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;NSCD_CLI=$<TARGET_FILE:nscd>;NSCD_PROBLEMS=${NSCD_TEST_PROBLEMS}")
endif()
