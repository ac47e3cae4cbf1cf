# The installable CMake package: exported targets nscd::core, nscd::fclib,
# nscd::engine and nscd::nlopt (when built with it), public headers under
# include/nscd/, nscd/version.hpp, nscdConfig.cmake and its version file.
#
# Public headers: the layers' own headers keep their in-project spelling
# (#include "solvers/solver.hpp" with the source root on the include path). For
# users they are <nscd/solvers/solver.hpp>: in the build tree a one-line forwarding
# header per public header (build/include/nscd/...), in an install a copy whose
# includes of other layer headers are rewritten to "nscd/...". Internal helpers
# (HDF5 support, temporary files, the backends' kernels) are not installed.

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(NSCD_GENERATED_INCLUDE_DIR ${PROJECT_BINARY_DIR}/include)
set(NSCD_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/nscd CACHE STRING
    "Where nscdConfig.cmake is installed (relative to the prefix)")
set(NSCD_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/nscd)  # nlopt_anchor.cpp (solvers/CMakeLists.txt)

# Eigen's alignment, fixed for the library and every consumer (docs/library.md). Eigen
# derives it from the instruction set (16 bytes with SSE2, 32 with AVX, 64 with
# AVX-512): a consumer built with -mavx2 / -march=native against a library built with
# the defaults would mix two heap allocators (glibc's malloc, or Eigen's own with the
# original pointer stored in front: freeing one with the other crashes) and two
# alignment assumptions (its inline copies of Eigen's code, which the linker may pick
# for the library too, make aligned 32-byte loads on 16-byte-aligned data). Fixed here:
# heap blocks are always 64-byte aligned by Eigen's own allocator (enough for every
# instruction set), fixed-size members 16-byte aligned (the same struct layouts).
# Eigen's own OpenMP parallelism is off as well (EIGEN_DONT_PARALLELIZE): compiled with
# -fopenmp, Eigen runs products such as H^T v (a row-major sparse times a vector) on
# omp_get_max_threads() threads, every core of the machine whatever the threads of
# SolverOptions / StepOptions say, and libgomp's workers then spin between those
# products: a one-thread step took 1.36 cores. nscd's threads are its own parallel
# loops, sized by the options.
set(NSCD_EIGEN_ALIGN_DEFINITIONS EIGEN_MAX_ALIGN_BYTES=64 EIGEN_MAX_STATIC_ALIGN_BYTES=16 EIGEN_DONT_PARALLELIZE)

configure_file(${PROJECT_SOURCE_DIR}/include/nscd/version.hpp.in
               ${NSCD_GENERATED_INCLUDE_DIR}/nscd/version.hpp @ONLY)

# nscd_library(target export_name): a library of the package (static, or shared
# with BUILD_SHARED_LIBS), nscd::export_name.
function(nscd_library target export_name)
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export_name}
                        OUTPUT_NAME nscd_${export_name})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${NSCD_GENERATED_INCLUDE_DIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(${target} PUBLIC cxx_std_20)
  # Our warnings and build-only flags, as private options (never exported).
  target_compile_options(${target} PRIVATE $<TARGET_PROPERTY:nscd_warnings,INTERFACE_COMPILE_OPTIONS>)
  target_compile_definitions(${target} PUBLIC ${NSCD_EIGEN_ALIGN_DEFINITIONS})
  add_library(nscd::${export_name} ALIAS ${target})
  set_property(GLOBAL APPEND PROPERTY NSCD_PACKAGE_TARGETS ${target})
endfunction()

# nscd_public_headers(layer header...): headers of layer/ that users include as
# <nscd/layer/header>.
function(nscd_public_headers layer)
  foreach(header IN LISTS ARGN)
    set(source ${PROJECT_SOURCE_DIR}/${layer}/${header})
    if(NOT EXISTS ${source})
      message(FATAL_ERROR "nscd: public header ${layer}/${header} does not exist")
    endif()
    file(CONFIGURE OUTPUT ${NSCD_GENERATED_INCLUDE_DIR}/nscd/${layer}/${header}
         CONTENT "#pragma once\n// Forwards to the source tree (build-tree use of nscd).\n#include \"${source}\"\n")
    set_property(GLOBAL APPEND PROPERTY NSCD_PUBLIC_HEADERS ${layer}/${header})
  endforeach()
endfunction()

function(nscd_package)
  # nscd::core: problems, Delassus assembly, error and every backend that needs only
  # Eigen and SuiteSparse. nscd::nlopt (solvers/CMakeLists.txt) is the nlopt backend's
  # own library, exported on its own (nscdNloptTargets.cmake): nscdConfig.cmake defines
  # it only where its dependency, NLopt, is there.
  add_library(nscd_core INTERFACE)
  target_link_libraries(nscd_core INTERFACE nscd_formulation nscd_solvers)
  set_target_properties(nscd_core PROPERTIES EXPORT_NAME core)
  add_library(nscd::core ALIAS nscd_core)
  if(NOT NSCD_INSTALL)
    return()
  endif()
  get_property(libraries GLOBAL PROPERTY NSCD_PACKAGE_TARGETS)
  list(REMOVE_ITEM libraries nscd_nlopt)
  set_target_properties(nscd_suitesparse PROPERTIES EXPORT_NAME suitesparse)
  set_target_properties(nscd_hdf5 PROPERTIES EXPORT_NAME hdf5)
  install(TARGETS ${libraries} nscd_core nscd_suitesparse nscd_hdf5 EXPORT nscdTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(EXPORT nscdTargets NAMESPACE nscd:: DESTINATION ${NSCD_INSTALL_CMAKEDIR})
  export(EXPORT nscdTargets NAMESPACE nscd:: FILE ${PROJECT_BINARY_DIR}/nscdTargets.cmake)
  if(TARGET nscd_nlopt)
    install(TARGETS nscd_nlopt EXPORT nscdNloptTargets
            ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
            LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
            RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
    install(EXPORT nscdNloptTargets NAMESPACE nscd:: DESTINATION ${NSCD_INSTALL_CMAKEDIR})
    install(FILES ${PROJECT_SOURCE_DIR}/solvers/nlopt_anchor.cpp DESTINATION ${NSCD_INSTALL_DATADIR})
    export(EXPORT nscdNloptTargets NAMESPACE nscd:: FILE ${PROJECT_BINARY_DIR}/nscdNloptTargets.cmake)
  endif()

  # Headers: the umbrella headers and version.hpp, then the layers' public headers
  # with their includes rewritten (see the top of this file).
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/nscd DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          FILES_MATCHING PATTERN "*.hpp")
  install(FILES ${NSCD_GENERATED_INCLUDE_DIR}/nscd/version.hpp
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/nscd)
  get_property(headers GLOBAL PROPERTY NSCD_PUBLIC_HEADERS)
  install(CODE "
    set(nscd_headers \"${headers}\")
    foreach(header IN LISTS nscd_headers)
      file(READ \"${PROJECT_SOURCE_DIR}/\${header}\" text)
      string(REGEX REPLACE \"#include \\\"(formulation|solvers|contact)/\" \"#include \\\"nscd/\\\\1/\" text \"\${text}\")
      set(destination \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_INCLUDEDIR}/nscd/\${header}\")
      message(STATUS \"Installing: \${destination}\")
      file(WRITE \"\${destination}\" \"\${text}\")
    endforeach()")

  configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/nscdConfig.cmake.in
    ${PROJECT_BINARY_DIR}/nscdConfig.cmake INSTALL_DESTINATION ${NSCD_INSTALL_CMAKEDIR})
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/nscdConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/nscdConfig.cmake ${PROJECT_BINARY_DIR}/nscdConfigVersion.cmake
          DESTINATION ${NSCD_INSTALL_CMAKEDIR})
endfunction()
