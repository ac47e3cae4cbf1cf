# experiments: the nscd CLI and its commands (cli/), the granular science: deposition,
# analysis, the biaxial driver and its summary (granular/), and the benchmarks (bench/).
file(GLOB NSCD_EXPERIMENTS_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/granular/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
list(FILTER NSCD_EXPERIMENTS_SOURCES EXCLUDE REGEX ".*/main_[^/]*\\.cpp$")
add_library(nscd_experiments STATIC ${NSCD_EXPERIMENTS_SOURCES})
target_link_libraries(nscd_experiments PUBLIC nscd_contact nscd_problem_zoo PRIVATE nscd_warnings nscd_hdf5 NLopt::nlopt MPI::MPI_C)
target_compile_definitions(nscd_experiments PRIVATE NSCD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(nscd cli/main_nscd.cpp)
target_link_libraries(nscd PRIVATE nscd_experiments nscd_warnings)
set_target_properties(nscd PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# Kernel benchmark: nsgs cost per contact update against the streaming bandwidth.
add_executable(nscd_bench_kernel bench/main_bench_kernel.cpp)
target_link_libraries(nscd_bench_kernel PRIVATE nscd_experiments nscd_warnings)
target_compile_definitions(nscd_bench_kernel PRIVATE NSCD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(nscd_bench_kernel PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
if(NSCD_INSTALL)
  include(GNUInstallDirs)
  install(TARGETS nscd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
