# The Python module nscd (pybind11): the package python/nscd/ (pure Python: argument
# handling, scipy.sparse conversion) around the extension nscd._nscd. Built into
# <build>/python/nscd; `cmake --install` puts it in NSCD_PYTHON_INSTALL_DIR.
# Python 3 and pybind11 are found in cmake/NscdDependencies.cmake.
set(NSCD_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING
    "Where `cmake --install` puts the Python package nscd (relative to the prefix)")
set(package_dir ${PROJECT_BINARY_DIR}/python/nscd)

pybind11_add_module(nscd_python module.cpp)
set_target_properties(nscd_python PROPERTIES OUTPUT_NAME _nscd LIBRARY_OUTPUT_DIRECTORY ${package_dir})
target_link_libraries(nscd_python PRIVATE nscd_core nscd_fclib nscd_contact nscd_warnings)
if(TARGET nscd_nlopt)
  target_link_libraries(nscd_python PRIVATE nscd_nlopt)  # nscd.solvers() lists nlopt
endif()

file(GLOB python_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/nscd/*.py)
set(copied)
foreach(source IN LISTS python_sources)
  get_filename_component(name ${source} NAME)
  add_custom_command(OUTPUT ${package_dir}/${name}
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${source} ${package_dir}/${name}
                     DEPENDS ${source})
  list(APPEND copied ${package_dir}/${name})
endforeach()
add_custom_target(nscd_python_package ALL DEPENDS ${copied})
add_dependencies(nscd_python nscd_python_package)

if(NSCD_INSTALL)
  install(TARGETS nscd_python LIBRARY DESTINATION ${NSCD_PYTHON_INSTALL_DIR}/nscd)
  install(FILES ${python_sources} DESTINATION ${NSCD_PYTHON_INSTALL_DIR}/nscd)
endif()
