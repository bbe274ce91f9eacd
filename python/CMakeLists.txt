# The tubempc Python module (docs/python.md): the compiled part _tubempc and the package
# python/tubempc/, assembled in <build>/python/tubempc so that PYTHONPATH=<build>/python
# imports it, and installed under lib/python3.X/dist-packages.
pybind11_add_module(_tubempc NO_EXTRAS src/module.cpp src/convert.cpp src/bind_config.cpp src/bind_run.cpp
                    src/bind_controller.cpp src/bind_checks.cpp)
target_link_libraries(_tubempc PRIVATE tubempc_commands tubempc_warnings)
set(TUBEMPC_PYTHON_PACKAGE ${CMAKE_BINARY_DIR}/python/tubempc)
set_target_properties(_tubempc PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${TUBEMPC_PYTHON_PACKAGE})
file(GLOB TUBEMPC_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tubempc/*.py)
set(copied "")
foreach(src IN LISTS TUBEMPC_PYTHON_SOURCES)
  get_filename_component(name ${src} NAME)
  add_custom_command(OUTPUT ${TUBEMPC_PYTHON_PACKAGE}/${name}
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${src}
                             ${TUBEMPC_PYTHON_PACKAGE}/${name}
                     DEPENDS ${src})
  list(APPEND copied ${TUBEMPC_PYTHON_PACKAGE}/${name})
endforeach()
add_custom_target(tubempc_python ALL DEPENDS ${copied} _tubempc)

set(TUBEMPC_PYTHON_INSTALL_DIR
    lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages/tubempc
    CACHE STRING "Where `cmake --install` puts the tubempc Python package (under the prefix)")
install(TARGETS _tubempc LIBRARY DESTINATION ${TUBEMPC_PYTHON_INSTALL_DIR})
install(FILES ${TUBEMPC_PYTHON_SOURCES} DESTINATION ${TUBEMPC_PYTHON_INSTALL_DIR})
