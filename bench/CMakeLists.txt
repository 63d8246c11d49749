find_package(benchmark REQUIRED)

# Speed: readers, calibration, the estimator, the one-hour pipeline and whole processes, each beside its floor.
add_executable(bench_speed bench_speed.cpp)
target_link_libraries(bench_speed PRIVATE kneeimu::report kneeimu::simulate benchmark::benchmark fmt::fmt)
# Whole `kneeimu` processes are timed against their floors too.
target_compile_definitions(bench_speed PRIVATE KNEEIMU_CLI="$<TARGET_FILE:kneeimu_cli>")
add_dependencies(bench_speed kneeimu_cli)

# Accuracy: error against truth (simulated hinge) for every mounting and fusion time constant.
add_executable(bench_accuracy bench_accuracy.cpp)
target_link_libraries(bench_accuracy PRIVATE kneeimu::angle kneeimu::simulate fmt::fmt)
target_compile_definitions(bench_accuracy PRIVATE KNEEIMU_SHARED_DIR="${KNEEIMU_SHARED_DIR}")

# Live path: update() latency (median, p99), the in-process line path, `kneeimu stream` throughput.
add_executable(bench_stream bench_stream.cpp)
target_link_libraries(bench_stream PRIVATE kneeimu::stream kneeimu::simulate benchmark::benchmark fmt::fmt)
target_compile_definitions(bench_stream PRIVATE KNEEIMU_CLI="$<TARGET_FILE:kneeimu_cli>")
add_dependencies(bench_stream kneeimu_cli)

# Large input (issue 8): time and peak RSS of the streamed calibrate -> angle path and of gait on a generated
# 24-hour recording (run by hand: build/bench/bench_large [--hours H]; ~1.1 GB of temp files).
add_executable(bench_large bench_large.cpp)
target_link_libraries(bench_large PRIVATE kneeimu::pipeline fmt::fmt)

# Calibration checks (issue 12): distributions of every refusal criterion over good and bad cases.
add_executable(bench_calibration bench_calibration.cpp)
target_link_libraries(bench_calibration PRIVATE kneeimu::calibrate kneeimu::simulate fmt::fmt)
target_compile_definitions(bench_calibration PRIVATE KNEEIMU_SHARED_DIR="${KNEEIMU_SHARED_DIR}")
# Gait detector (issues 12.3, 18.10): detection rate and event timing on a grid of synthetic walks
# (tests/gait_signal.hpp) and through the IMU simulator; time of a continuous 1/4/24-hour walk.
add_executable(bench_gait bench_gait.cpp)
target_include_directories(bench_gait PRIVATE ${PROJECT_SOURCE_DIR}/tests)
# The simulated cases the tests use too (tests/support/sim_cases.hpp).
foreach(b bench_speed bench_stream bench_calibration bench_accuracy)
  target_include_directories(${b} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
endforeach()
target_link_libraries(bench_gait PRIVATE kneeimu::kneeimu kneeimu::simulate fmt::fmt)
