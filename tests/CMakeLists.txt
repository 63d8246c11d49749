find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/test_*.cpp is one test program.
file(GLOB KNEEIMU_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
set(KNEEIMU_TESTS)
foreach(f IN LISTS KNEEIMU_TEST_SOURCES)
  get_filename_component(t ${f} NAME_WE)
  list(APPEND KNEEIMU_TESTS ${t})
endforeach()
# Each test links only the stage it tests (and what that stage needs).
set(test_xsens_text_LIBS kneeimu::read)
set(test_align_LIBS kneeimu::align)
set(test_simulate_LIBS kneeimu::simulate)
set(test_calibrate_LIBS kneeimu::calibrate kneeimu::simulate)
set(test_readers_LIBS kneeimu::kneeimu ${HDF5_C_LIBRARIES})
set(test_angle_LIBS kneeimu::angle kneeimu::simulate)
set(test_real_LIBS kneeimu::angle)
set(test_gait_LIBS kneeimu::kneeimu nlohmann_json::nlohmann_json)
set(test_modules_LIBS ${HDF5_C_LIBRARIES})  # runs the command line only; writes .h5 files
foreach(t IN LISTS KNEEIMU_TESTS)
  if(NOT DEFINED ${t}_LIBS)
    set(${t}_LIBS kneeimu::kneeimu)
  endif()
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE ${${t}_LIBS} GTest::gtest_main fmt::fmt)
  target_include_directories(${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(${t} PRIVATE
    KNEEIMU_SHARED_DIR="${KNEEIMU_SHARED_DIR}"
    KNEEIMU_CLI="$<TARGET_FILE:kneeimu_cli>")
  gtest_discover_tests(${t} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endforeach()
if(TARGET test_readers)
  target_include_directories(test_readers PRIVATE ${HDF5_C_INCLUDE_DIRS})
endif()
if(TARGET test_modules)
  target_include_directories(test_modules PRIVATE ${HDF5_C_INCLUDE_DIRS})
  target_compile_definitions(test_modules PRIVATE KNEEIMU_MODULE_BUILD_DIR="${KNEEIMU_MODULE_OUTPUT_DIR}"
    KNEEIMU_BUILD_DIR="${PROJECT_BINARY_DIR}" KNEEIMU_CMAKE_COMMAND="${CMAKE_COMMAND}")
endif()
# Tests that run the command line need it built.
foreach(t IN LISTS KNEEIMU_TESTS)
  add_dependencies(${t} kneeimu_cli)
endforeach()
