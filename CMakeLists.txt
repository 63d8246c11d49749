cmake_minimum_required(VERSION 3.25)
project(kneeimu VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(KNEEIMU_BUILD_TESTS "Build the GoogleTest suite" ON)
option(KNEEIMU_BUILD_BENCH "Build the Google Benchmark programs" ON)
# Where the shared reference data lives (tests skip with a message where it is absent).
set(KNEEIMU_SHARED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared" CACHE PATH "Shared reference data")
include(cmake/sanitize.cmake)

find_package(Eigen3 REQUIRED)
find_package(Ceres REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(FastFloat REQUIRED)

# One library per stage; each links only the stages before it, so the one-way data flow
# (read -> align -> calibrate -> angle -> gait -> write) is enforced by the build. fmt is used
# header-only, so no command loads libfmt.so (one object less to map and search at start; docs/startup.md).
function(kneeimu_stage name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(kneeimu_${name} STATIC ${ARG_SOURCES})
  add_library(kneeimu::${name} ALIAS kneeimu_${name})
  target_include_directories(kneeimu_${name}
    PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(kneeimu_${name} PUBLIC Eigen3::Eigen ${ARG_DEPS}
    PRIVATE fmt::fmt-header-only ${ARG_PRIVATE_DEPS})
  target_compile_options(kneeimu_${name} PRIVATE -Wall -Wextra)
endfunction()

# Each stage's sources are the .cpp files in its folder.
foreach(stage util read align simulate calibrate angle gait report stream pipeline)
  file(GLOB KNEEIMU_${stage}_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/${stage}/*.cpp)
endforeach()
find_package(HDF5 REQUIRED COMPONENTS C)
include(cmake/modules.cmake)

# The APDM .h5 reader is the module libkneeimu_apdm_h5.so (the read stage's apdm_h5_loader.cpp
# loads it); Olsson's axis fit, the one calibration fit that uses Ceres, is the module
# libkneeimu_olsson.so (olsson_loader.cpp). The default fits are in the calibrate stage library.
set(KNEEIMU_APDM_H5_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/read/apdm_h5.cpp)
list(REMOVE_ITEM KNEEIMU_read_SOURCES ${KNEEIMU_APDM_H5_SOURCES})
set(KNEEIMU_OLSSON_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/calibrate/axis_olsson.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/calibrate/olsson_module.cpp)
list(REMOVE_ITEM KNEEIMU_calibrate_SOURCES ${KNEEIMU_OLSSON_SOURCES})

kneeimu_stage(util SOURCES ${KNEEIMU_util_SOURCES} PRIVATE_DEPS ${CMAKE_DL_LIBS})
target_compile_definitions(kneeimu_util PRIVATE KNEEIMU_MODULE_VERSION="${KNEEIMU_MODULE_VERSION}"
  KNEEIMU_MODULE_RELDIR="${KNEEIMU_MODULE_RELDIR}" KNEEIMU_MODULE_SUBDIR="${KNEEIMU_MODULE_INSTALL_DIR}")
kneeimu_stage(read SOURCES ${KNEEIMU_read_SOURCES}
  DEPS kneeimu_util PRIVATE_DEPS FastFloat::fast_float nlohmann_json::nlohmann_json)
kneeimu_module(apdm_h5 SOURCES ${KNEEIMU_APDM_H5_SOURCES} DEPS kneeimu_read ${HDF5_C_LIBRARIES})
target_include_directories(kneeimu_apdm_h5_module PRIVATE ${HDF5_C_INCLUDE_DIRS})
kneeimu_stage(align SOURCES ${KNEEIMU_align_SOURCES} DEPS kneeimu_read)
kneeimu_stage(simulate SOURCES ${KNEEIMU_simulate_SOURCES}
  DEPS kneeimu_read PRIVATE_DEPS nlohmann_json::nlohmann_json)
kneeimu_stage(calibrate SOURCES ${KNEEIMU_calibrate_SOURCES}
  DEPS kneeimu_align PRIVATE_DEPS nlohmann_json::nlohmann_json)
# The hinge fit's per-sample loop vectorises only where sqrt need not set errno (its argument is >= 1e-12).
set_source_files_properties(src/calibrate/axis_hinge.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
kneeimu_module(olsson SOURCES ${KNEEIMU_OLSSON_SOURCES} DEPS kneeimu_calibrate Ceres::ceres)
# The stages the modules link: their code goes into a shared object too.
foreach(stage util read align calibrate)
  set_property(TARGET kneeimu_${stage} PROPERTY POSITION_INDEPENDENT_CODE ON)
endforeach()
kneeimu_stage(angle SOURCES ${KNEEIMU_angle_SOURCES} DEPS kneeimu_calibrate)
kneeimu_stage(gait SOURCES ${KNEEIMU_gait_SOURCES} DEPS kneeimu_angle
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
kneeimu_stage(report SOURCES ${KNEEIMU_report_SOURCES} DEPS kneeimu_gait
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
# Live processing: reads samples as they arrive and drives the angle and gait stages.
kneeimu_stage(stream SOURCES ${KNEEIMU_stream_SOURCES} DEPS kneeimu_gait kneeimu_read PRIVATE_DEPS FastFloat::fast_float)
include(cmake/report_assets.cmake)
# The top: the one trial run, input resolution, the study manifest and summary, the demo. The
# command line and bench_large call it; nothing below links it.
kneeimu_stage(pipeline SOURCES ${KNEEIMU_pipeline_SOURCES} DEPS kneeimu_report kneeimu_simulate)

# The whole toolkit as one target.
add_library(kneeimu INTERFACE)
add_library(kneeimu::kneeimu ALIAS kneeimu)
target_link_libraries(kneeimu INTERFACE kneeimu_pipeline kneeimu_report kneeimu_simulate kneeimu_stream)

file(GLOB KNEEIMU_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/*.cpp)
add_executable(kneeimu_cli ${KNEEIMU_APP_SOURCES})
set_target_properties(kneeimu_cli PROPERTIES OUTPUT_NAME kneeimu)
target_link_libraries(kneeimu_cli PRIVATE kneeimu::kneeimu CLI11::CLI11 fmt::fmt-header-only)
target_compile_options(kneeimu_cli PRIVATE -Wall -Wextra)

if(KNEEIMU_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(KNEEIMU_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(KNEEIMU_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
# The Python module `kneeimu` (python/CMakeLists.txt; KNEEIMU_BUILD_PYTHON, on where pybind11,
# python3-dev and NumPy are found).
add_subdirectory(python)

set(KNEEIMU_MODULE_CONSUMER_DIRS . python)
foreach(dir tests bench fuzz)
  string(TOUPPER ${dir} DIR)
  if(KNEEIMU_BUILD_${DIR})
    list(APPEND KNEEIMU_MODULE_CONSUMER_DIRS ${dir})
  endif()
endforeach()
kneeimu_modules_for_consumers(${KNEEIMU_MODULE_CONSUMER_DIRS})
install(TARGETS kneeimu_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
