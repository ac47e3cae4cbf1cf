# experiments: the applications, in three libraries layered granular <- cli <- bench:
#   granular/ (nscd_granular): the granular science: deposition, micromechanical analysis,
#             the biaxial driver and its summary, the quasi-static check, config files,
#             XDMF output; it never depends on the CLI (bad input: InputError);
#   cli/      (nscd_cli): the command-line toolkit, the solver flags and the commands;
#   bench/    (nscd_bench): nscd bench, nscd bench-step and the kernel benchmark.
# nscd_experiments is all three (what the tests link).
function(nscd_experiments_library target folder)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  list(FILTER sources EXCLUDE REGEX ".*/main_[^/]*\\.cpp$")
  add_library(${target} STATIC ${sources})
  target_link_libraries(${target} PRIVATE nscd_warnings nscd_hdf5)
  target_compile_definitions(${target} PRIVATE NSCD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endfunction()

nscd_experiments_library(nscd_granular granular)
target_link_libraries(nscd_granular PUBLIC nscd_contact PRIVATE NLopt::nlopt)
nscd_experiments_library(nscd_cli cli)
target_link_libraries(nscd_cli PUBLIC nscd_granular nscd_problem_zoo PRIVATE MPI::MPI_C)
if(TARGET nscd_nlopt)
  target_link_libraries(nscd_cli PUBLIC nscd_nlopt)  # the CLI has every backend
endif()
nscd_experiments_library(nscd_bench bench)
target_link_libraries(nscd_bench PUBLIC nscd_cli nscd_granular)
add_library(nscd_experiments INTERFACE)
target_link_libraries(nscd_experiments INTERFACE nscd_granular nscd_cli nscd_bench)

add_executable(nscd cli/main_nscd.cpp)
target_link_libraries(nscd PRIVATE nscd_cli nscd_bench nscd_warnings)
set_target_properties(nscd PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# Kernel benchmark: nsgs cost per contact update against the streaming bandwidth.
add_executable(nscd_bench_kernel bench/main_bench_kernel.cpp)
target_link_libraries(nscd_bench_kernel PRIVATE nscd_solvers nscd_fclib nscd_problem_zoo nscd_warnings)
target_compile_definitions(nscd_bench_kernel PRIVATE NSCD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(nscd_bench_kernel PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
if(NSCD_INSTALL)
  include(GNUInstallDirs)
  install(TARGETS nscd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
