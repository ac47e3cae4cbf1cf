# solvers: backends behind one interface and one registry (depends on formulation only).
file(GLOB NSCD_SOLVERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(NOT NSCD_WITH_NLOPT)
  list(FILTER NSCD_SOLVERS_SOURCES EXCLUDE REGEX ".*/nlopt_tresca\\.cpp$")
endif()
add_library(nscd_solvers ${NSCD_SOLVERS_SOURCES})
nscd_library(nscd_solvers solvers)
target_link_libraries(nscd_solvers
  PUBLIC nscd_formulation
  PRIVATE nscd_suitesparse OpenMP::OpenMP_CXX)
if(NSCD_WITH_NLOPT)
  target_link_libraries(nscd_solvers PRIVATE NLopt::nlopt)
  target_compile_definitions(nscd_solvers PRIVATE NSCD_WITH_NLOPT=1)
endif()
nscd_public_headers(solvers solver.hpp options.hpp report.hpp solve.hpp defaults.hpp
                    nsgs_options.hpp fb_newton_options.hpp lemke_options.hpp nlopt_options.hpp pg_options.hpp
                    ipm_options.hpp)
