# The Python package `r2r`: the compiled module r2r._r2r (pybind11) and the pure-Python package
# around it, laid out at <build dir>/python/r2r/ so that PYTHONPATH=<build dir>/python imports it.
# Built with Debian's /usr/bin/python3 (python3-dev, pybind11-dev, python3-numpy) unless
# Python_EXECUTABLE says otherwise; skipped with a message when they are missing. docs/python.md.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the r2r package")
endif()
if(NOT DEFINED PYTHON_EXECUTABLE AND DEFINED Python_EXECUTABLE)
  set(PYTHON_EXECUTABLE ${Python_EXECUTABLE} CACHE FILEPATH "Python interpreter (pybind11's legacy name)")
endif()
find_package(Python 3.8 COMPONENTS Interpreter Development.Module)
if(Python_FOUND)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "r2r Python package: skipped (needs python3-dev and pybind11-dev; see scripts/install-deps.sh)")
  return()
endif()
execute_process(COMMAND ${Python_EXECUTABLE} -c "import numpy" RESULT_VARIABLE R2R_NUMPY_RC OUTPUT_QUIET ERROR_QUIET)
if(NOT R2R_NUMPY_RC EQUAL 0)
  message(STATUS "r2r Python package: skipped (${Python_EXECUTABLE} has no numpy: install python3-numpy)")
  return()
endif()
message(STATUS "r2r Python package: ${Python_EXECUTABLE} (${Python_VERSION}), pybind11 ${pybind11_VERSION}")

set(R2R_PY_DIR ${PROJECT_BINARY_DIR}/python/r2r)
file(GLOB R2R_PY_BINDINGS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# The module links the project's libraries (position-independent static libraries, the same objects
# as the r2r tool's, so Python runs are bit-identical to the CLI's: tests/python) and binds only
# their public headers (include/r2r). NO_EXTRAS: no LTO. --exclude-libs: the libraries' symbols
# stay inside the module.
pybind11_add_module(_r2r MODULE NO_EXTRAS ${R2R_PY_BINDINGS})
target_link_libraries(_r2r PRIVATE r2r_study r2r_io r2r_ident r2r_flags)
if(TARGET r2r_nmpc)
  target_link_libraries(_r2r PRIVATE r2r_nmpc)
endif()
target_link_options(_r2r PRIVATE -Wl,--exclude-libs,ALL)
target_compile_definitions(_r2r PRIVATE R2R_VERSION="${PROJECT_VERSION}")
set_target_properties(_r2r PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${R2R_PY_DIR} CXX_VISIBILITY_PRESET hidden
                      VISIBILITY_INLINES_HIDDEN ON)

# The pure-Python files and the paper scenarios (package data) next to the module.
file(GLOB R2R_PY_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/r2r/*.py)
set(R2R_PY_COPIES)
foreach(f ${R2R_PY_FILES} ${PROJECT_SOURCE_DIR}/scenarios/paper-tension-step.toml
        ${PROJECT_SOURCE_DIR}/scenarios/paper-speed-up.toml)
  get_filename_component(name ${f} NAME)
  if(name MATCHES "\\.toml$")
    set(dst ${R2R_PY_DIR}/scenarios/${name})
  else()
    set(dst ${R2R_PY_DIR}/${name})
  endif()
  add_custom_command(OUTPUT ${dst} COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${dst} DEPENDS ${f}
                     COMMENT "r2r package: ${name}")
  list(APPEND R2R_PY_COPIES ${dst})
endforeach()
add_custom_target(r2r_python ALL DEPENDS ${R2R_PY_COPIES})
add_dependencies(_r2r r2r_python)

# cmake --install <build dir> --component python --prefix <venv or ~/.local>
execute_process(
  COMMAND ${Python_EXECUTABLE} -c
          "import sysconfig; print(sysconfig.get_path('platlib', 'posix_prefix', vars={'base': '.', 'platbase': '.'}))"
  OUTPUT_VARIABLE R2R_PY_SITE OUTPUT_STRIP_TRAILING_WHITESPACE)
string(REGEX REPLACE "^\\./" "" R2R_PY_SITE "${R2R_PY_SITE}")
set(R2R_PYTHON_INSTALL_DIR "${R2R_PY_SITE}" CACHE STRING "Install directory of the r2r package, relative to the prefix")
install(TARGETS _r2r LIBRARY DESTINATION ${R2R_PYTHON_INSTALL_DIR}/r2r COMPONENT python EXCLUDE_FROM_ALL)
# Identification (issue 21): the Ceres solver object beside the module, found through $ORIGIN.
install(TARGETS r2r_ident_solver LIBRARY DESTINATION ${R2R_PYTHON_INSTALL_DIR}/r2r COMPONENT python EXCLUDE_FROM_ALL)
set_property(TARGET _r2r APPEND PROPERTY INSTALL_RPATH "$ORIGIN")
install(FILES ${R2R_PY_FILES} DESTINATION ${R2R_PYTHON_INSTALL_DIR}/r2r COMPONENT python EXCLUDE_FROM_ALL)
install(FILES ${PROJECT_SOURCE_DIR}/scenarios/paper-tension-step.toml ${PROJECT_SOURCE_DIR}/scenarios/paper-speed-up.toml
        DESTINATION ${R2R_PYTHON_INSTALL_DIR}/r2r/scenarios COMPONENT python EXCLUDE_FROM_ALL)
