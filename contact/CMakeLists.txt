# contact: bodies, detection, time stepping (depends on solvers and formulation):
# nscd::engine.
file(GLOB NSCD_CONTACT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(nscd_contact ${NSCD_CONTACT_SOURCES})
nscd_library(nscd_contact engine)
target_link_libraries(nscd_contact
  PUBLIC nscd_solvers nscd_fclib
  PRIVATE nscd_hdf5 OpenMP::OpenMP_CXX)
nscd_public_headers(contact bodies.hpp contacts.hpp detection.hpp geometry.hpp stepper.hpp snapshot.hpp)
