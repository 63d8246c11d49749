# The Python module `kneeimu` (pybind11): the stages' C++ API with NumPy arrays (docs/python.md).
# Built into ${CMAKE_CURRENT_BINARY_DIR} as an importable package (build/python/kneeimu/...);
# `pip install --no-build-isolation .` (setup.py) builds this same target.

# Debian's NumPy, pytest and pandas belong to /usr/bin/python3: a python3 earlier on PATH without
# NumPy (pyenv, conda) would hide it, so take the first candidate that imports numpy.
if(NOT DEFINED Python3_EXECUTABLE)
  find_program(KNEEIMU_PATH_PYTHON3 NAMES python3)
  foreach(candidate IN ITEMS "${KNEEIMU_PATH_PYTHON3}" /usr/bin/python3)
    if(candidate AND EXISTS "${candidate}")
      execute_process(COMMAND "${candidate}" -c "import numpy" RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
      if(rc EQUAL 0)
        set(Python3_EXECUTABLE "${candidate}")
        break()
      endif()
    endif()
  endforeach()
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
if(Python3_FOUND)
  find_package(pybind11 CONFIG)
endif()
if(Python3_FOUND AND pybind11_FOUND)
  set(KNEEIMU_PYTHON_DEPS_FOUND ON)
else()
  set(KNEEIMU_PYTHON_DEPS_FOUND OFF)
endif()
option(KNEEIMU_BUILD_PYTHON "Build the Python module (needs python3-dev, python3-numpy, pybind11-dev)"
       ${KNEEIMU_PYTHON_DEPS_FOUND})
if(NOT KNEEIMU_BUILD_PYTHON)
  message(STATUS "kneeimu: Python module not built (KNEEIMU_BUILD_PYTHON=OFF)")
  return()
endif()
if(NOT KNEEIMU_PYTHON_DEPS_FOUND)
  message(FATAL_ERROR "KNEEIMU_BUILD_PYTHON=ON needs python3-dev, python3-numpy and pybind11-dev "
                      "(scripts/setup.sh installs them)")
endif()

# The stage libraries are static; linked into a shared module their code must be position
# independent (no change of results: the same arithmetic, only the addressing).
foreach(stage util read align simulate calibrate angle gait)
  set_property(TARGET kneeimu_${stage} PROPERTY POSITION_INDEPENDENT_CODE ON)
endforeach()

set(pkg_dir "${CMAKE_CURRENT_BINARY_DIR}/kneeimu")
file(GLOB KNEEIMU_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pybind11_add_module(kneeimu_python ${KNEEIMU_PY_SOURCES})
target_link_libraries(kneeimu_python PRIVATE kneeimu::gait kneeimu::simulate Python3::NumPy
                      fmt::fmt nlohmann_json::nlohmann_json)
target_include_directories(kneeimu_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_options(kneeimu_python PRIVATE -Wall -Wextra)
set_target_properties(kneeimu_python PROPERTIES OUTPUT_NAME _kneeimu LIBRARY_OUTPUT_DIRECTORY "${pkg_dir}")
# kneeimu's modules (cmake/modules.cmake) beside the extension, which looks for them there (and
# setup.py installs them from there).
set(module_copies)
foreach(module kneeimu_apdm_h5_module kneeimu_olsson_module)
  get_target_property(name ${module} OUTPUT_NAME)
  set(copy "${pkg_dir}/lib${name}.so")
  add_custom_command(OUTPUT "${copy}" COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:${module}> "${copy}"
                     DEPENDS ${module} VERBATIM)
  list(APPEND module_copies "${copy}")
endforeach()
add_custom_target(kneeimu_python_modules ALL DEPENDS ${module_copies})
add_dependencies(kneeimu_python kneeimu_python_modules)

# The pure-Python part of the package beside the extension, copied at build time.
file(GLOB KNEEIMU_PY_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/kneeimu/*.py)
set(copied)
foreach(f IN LISTS KNEEIMU_PY_FILES)
  get_filename_component(name "${f}" NAME)
  add_custom_command(OUTPUT "${pkg_dir}/${name}" COMMAND ${CMAKE_COMMAND} -E copy "${f}" "${pkg_dir}/${name}"
                     DEPENDS "${f}" VERBATIM)
  list(APPEND copied "${pkg_dir}/${name}")
endforeach()
add_custom_target(kneeimu_python_files ALL DEPENDS ${copied})
add_dependencies(kneeimu_python kneeimu_python_files)

# pytest on tests/python with the build-tree module, the CLI (results must equal its files) and
# ../shared (tests needing it skip where it is absent).
if(KNEEIMU_BUILD_TESTS)
  add_test(NAME python_tests
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/tests/python)
  set_tests_properties(python_tests PROPERTIES TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};KNEEIMU_CLI=$<TARGET_FILE:kneeimu_cli>;KNEEIMU_SHARED_DIR=${KNEEIMU_SHARED_DIR};PYTHONDONTWRITEBYTECODE=1")
endif()
