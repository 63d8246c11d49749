find_package(GTest REQUIRED)
include(GoogleTest)

set(KNEEIMU_TESTS
  test_xsens_text
  test_align
  test_simulate
  test_calibrate
  test_angle
  test_cli
)
# Each test links only the stage it tests (and what that stage needs).
set(test_xsens_text_LIBS kneeimu::read)
set(test_align_LIBS kneeimu::align)
set(test_simulate_LIBS kneeimu::simulate)
set(test_calibrate_LIBS kneeimu::calibrate kneeimu::simulate)
set(test_angle_LIBS kneeimu::kneeimu)
set(test_cli_LIBS kneeimu::kneeimu)
foreach(t IN LISTS KNEEIMU_TESTS)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE ${${t}_LIBS} GTest::gtest_main fmt::fmt)
  target_include_directories(${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(${t} PRIVATE
    KNEEIMU_SHARED_DIR="${KNEEIMU_SHARED_DIR}"
    KNEEIMU_CLI="$<TARGET_FILE:kneeimu_cli>")
  gtest_discover_tests(${t} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endforeach()
add_dependencies(test_cli kneeimu_cli)
