# The Python package fishmocap (docs/python.md): the extension _fishmocap over
# the static libraries, and the package's Python files beside it in
# ${CMAKE_BINARY_DIR}/python/fishmocap, so that PYTHONPATH=build/python
# imports it from the build folder.
set(package_dir ${CMAKE_BINARY_DIR}/python/fishmocap)

pybind11_add_module(_fishmocap bindings.cc)
set(python_modules fishmocap_pipeline fishmocap_model fishmocap_scene fishmocap_camera fishmocap_util)
fishmocap_check_layers(python 10 ${python_modules})
target_link_libraries(_fishmocap PRIVATE ${python_modules})
set_target_properties(_fishmocap PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${package_dir})

set(package_sources __init__.py results.py)
foreach(source ${package_sources})
  configure_file(fishmocap/${source} ${package_dir}/${source} COPYONLY)
endforeach()

# cmake --install BUILD --component python --prefix VENV: into
# VENV/FISHMOCAP_PYTHON_INSTALL_DIR/fishmocap, by default a virtual
# environment's site-packages for this interpreter's version.
execute_process(COMMAND ${Python_EXECUTABLE} -c "import sys; print('lib/python%d.%d/site-packages' % sys.version_info[:2])"
                OUTPUT_VARIABLE default_install_dir OUTPUT_STRIP_TRAILING_WHITESPACE)
set(FISHMOCAP_PYTHON_INSTALL_DIR "${default_install_dir}" CACHE STRING
    "Folder that receives the package fishmocap, relative to the install prefix (or absolute)")
install(TARGETS _fishmocap LIBRARY DESTINATION ${FISHMOCAP_PYTHON_INSTALL_DIR}/fishmocap COMPONENT python
        EXCLUDE_FROM_ALL)
list(TRANSFORM package_sources PREPEND ${package_dir}/)
install(FILES ${package_sources} DESTINATION ${FISHMOCAP_PYTHON_INSTALL_DIR}/fishmocap COMPONENT python
        EXCLUDE_FROM_ALL)

if(FISHMOCAP_BUILD_TESTS)
  # pytest over tests/: each test compares the package with the fishmocap
  # binary's output, or with ground truth.
  add_test(NAME python_tests
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_tests PROPERTIES
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;FISHMOCAP_BINARY=$<TARGET_FILE:fishmocap>;FISHMOCAP_SOURCE_DIR=${PROJECT_SOURCE_DIR};FISHMOCAP_TEST_WORK=${CMAKE_CURRENT_BINARY_DIR}/work;MPLBACKEND=Agg"
    TIMEOUT 900 COST 5000)
endif()
