# solvers: backends behind one interface and one registry (depends on formulation only).
# nscd_solvers (in nscd::core) has every backend that needs only Eigen and SuiteSparse;
# the nlopt backend is its own library, nscd_nlopt (nscd::nlopt), the only one that
# needs NLopt. The registry lists nlopt when a program links nscd_nlopt (solver.cpp).
file(GLOB NSCD_SOLVERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER NSCD_SOLVERS_SOURCES EXCLUDE REGEX ".*/nlopt_(tresca|anchor)\\.cpp$")
add_library(nscd_solvers ${NSCD_SOLVERS_SOURCES})
nscd_library(nscd_solvers solvers)
target_link_libraries(nscd_solvers
  PUBLIC nscd_formulation
  PRIVATE nscd_suitesparse OpenMP::OpenMP_CXX)
nscd_public_headers(solvers solver.hpp options.hpp report.hpp solve.hpp defaults.hpp
                    nsgs_options.hpp fb_newton_options.hpp lemke_options.hpp nlopt_options.hpp pg_options.hpp
                    ipm_options.hpp)

if(NSCD_WITH_NLOPT)
  add_library(nscd_nlopt nlopt_tresca.cpp)
  nscd_library(nscd_nlopt nlopt)
  target_link_libraries(nscd_nlopt
    PUBLIC nscd_solvers
    PRIVATE NLopt::nlopt)
  # The registry's reference to the backend's entry is weak, and a weak reference pulls
  # nothing out of a static archive, nor keeps a shared library under --as-needed:
  # whoever links nscd::nlopt asks for the entry (--undefined: the archive member) and
  # compiles nlopt_anchor.cpp, a strong reference from its own objects (the shared library).
  target_link_options(nscd_nlopt INTERFACE "LINKER:--undefined=nscd_nlopt_solver_entry")
  target_sources(nscd_nlopt INTERFACE
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/nlopt_anchor.cpp>
    $<INSTALL_INTERFACE:$<INSTALL_PREFIX>/${NSCD_INSTALL_DATADIR}/nlopt_anchor.cpp>)
endif()
