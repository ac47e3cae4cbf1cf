# Finds nscd's dependencies (Debian bookworm packages). A missing one stops the
# configuration with a message that names the Debian package to install.

macro(nscd_require found what package)
  if(NOT ${found})
    message(FATAL_ERROR "nscd: ${what} not found. Install the Debian package: apt-get install ${package}")
  endif()
endmacro()

find_package(Eigen3 3.4 QUIET NO_MODULE)
nscd_require(Eigen3_FOUND "Eigen 3.4" libeigen3-dev)

# OpenMP (GCC's libgomp, part of the compiler): the threads inside one solve or step
# (SolverOptions::threads, StepOptions::threads).
find_package(OpenMP QUIET COMPONENTS CXX)
nscd_require(OpenMP_CXX_FOUND "OpenMP for C++ (GCC's libgomp)" build-essential)

find_package(HDF5 QUIET COMPONENTS C)
nscd_require(HDF5_FOUND "HDF5 (C library)" libhdf5-dev)

if(NSCD_WITH_NLOPT OR NSCD_BUILD_CLI)  # the nlopt backend; the experiments use NLopt too
  find_package(NLopt QUIET CONFIG)
  nscd_require(NLopt_FOUND "NLopt" libnlopt-cxx-dev)
endif()

# MPI (OpenMPI): `nscd sweep` started by mpirun or srun farms its runs over the ranks.
# The C API only; mpirun (openmpi-bin) runs the sweep and its test. Only the CLI needs it.
if(NSCD_BUILD_CLI)
  find_package(MPI QUIET COMPONENTS C)
  nscd_require(MPI_C_FOUND "MPI (C library)" libopenmpi-dev)
  find_program(NSCD_MPIEXEC NAMES mpirun mpiexec HINTS ${MPIEXEC_EXECUTABLE})
  nscd_require(NSCD_MPIEXEC "mpirun" openmpi-bin)
endif()

# SuiteSparse 5.x (bookworm) ships no CMake package: find headers and libraries.
find_path(SUITESPARSE_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
nscd_require(SUITESPARSE_INCLUDE_DIR "SuiteSparse headers (cholmod.h)" libsuitesparse-dev)
set(NSCD_SUITESPARSE_LIBS)
foreach(lib cholmod umfpack klu btf amd colamd camd ccolamd suitesparseconfig)
  find_library(SUITESPARSE_${lib}_LIBRARY ${lib})
  nscd_require(SUITESPARSE_${lib}_LIBRARY "SuiteSparse library lib${lib}" libsuitesparse-dev)
  list(APPEND NSCD_SUITESPARSE_LIBS ${SUITESPARSE_${lib}_LIBRARY})
endforeach()
# nscd_suitesparse and nscd_hdf5 are exported with the package (static libraries
# name them as link dependencies): system paths only.
add_library(nscd_suitesparse INTERFACE)
target_include_directories(nscd_suitesparse SYSTEM INTERFACE ${SUITESPARSE_INCLUDE_DIR})
target_link_libraries(nscd_suitesparse INTERFACE ${NSCD_SUITESPARSE_LIBS})

add_library(nscd_hdf5 INTERFACE)
target_include_directories(nscd_hdf5 SYSTEM INTERFACE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
target_link_libraries(nscd_hdf5 INTERFACE ${HDF5_C_LIBRARIES} ${HDF5_LIBRARIES})
target_compile_definitions(nscd_hdf5 INTERFACE ${HDF5_DEFINITIONS})

if(NSCD_BUILD_TESTS)
  find_package(Catch2 2.13 QUIET)
  nscd_require(Catch2_FOUND "Catch2 2.13" catch2)
endif()

if(NSCD_BUILD_PYTHON)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)  # Debian's, with numpy and scipy
  endif()
  find_package(Python3 3.9 QUIET COMPONENTS Interpreter Development.Module)
  nscd_require(Python3_FOUND "Python 3 headers" python3-dev)
  find_package(pybind11 2.10 QUIET CONFIG)
  nscd_require(pybind11_FOUND "pybind11" pybind11-dev)
endif()
