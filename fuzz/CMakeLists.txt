# libFuzzer targets (issue 8). Configure with clang and -DKNEEIMU_BUILD_FUZZ=ON; see fuzz/README.md.
# cmake/sanitize.cmake already builds everything with -fsanitize=fuzzer-no-link,address,undefined;
# the targets link libFuzzer's main with -fsanitize=fuzzer.
set(KNEEIMU_FUZZ_TARGETS fuzz_xsens_text fuzz_read_imu fuzz_mtb fuzz_apdm_h5 fuzz_calibrate_angle
    fuzz_load_calibration fuzz_stream fuzz_report)
set(fuzz_xsens_text_LIBS kneeimu::align)
set(fuzz_read_imu_LIBS kneeimu::align)
set(fuzz_mtb_LIBS kneeimu::align)
set(fuzz_apdm_h5_LIBS kneeimu::read)
set(fuzz_calibrate_angle_LIBS kneeimu::angle)
set(fuzz_load_calibration_LIBS kneeimu::angle)
set(fuzz_stream_LIBS kneeimu::stream)
set(fuzz_report_LIBS kneeimu::report)
foreach(t IN LISTS KNEEIMU_FUZZ_TARGETS)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE ${${t}_LIBS} fmt::fmt-header-only)  # as the stages use fmt
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
  target_compile_options(${t} PRIVATE -fsanitize=fuzzer)
endforeach()

# The code of kneeimu's modules (cmake/modules.cmake) is linked into the targets that reach it. A
# module is dlopen'd on first use, after libFuzzer has registered the program's coverage counters:
# its own edges would not count (measured: fuzz_calibrate_angle's coverage stayed within the
# program's 2045 counters, none in src/calibrate's fit code) and the fuzzer would run blind there.
# Olsson's fit (KNEEIMU_OLSSON_SOURCES, the one fit in a module) is called through linked_olsson.cpp and
# the .h5 reader through linked_apdm_h5.cpp, each in place of its stage's loader (olsson_loader.cpp,
# apdm_h5_loader.cpp), which the linker then takes from no library. The other fits are in the calibrate
# stage's library, linked as usual.
foreach(t fuzz_calibrate_angle fuzz_stream)
  target_sources(${t} PRIVATE ${KNEEIMU_OLSSON_SOURCES} linked_olsson.cpp)
  target_link_libraries(${t} PRIVATE Ceres::ceres nlohmann_json::nlohmann_json)
endforeach()
# fuzz_read_imu detects formats from content, so it can reach the .h5 reader too.
foreach(t fuzz_apdm_h5 fuzz_read_imu)
  target_sources(${t} PRIVATE ${KNEEIMU_APDM_H5_SOURCES} linked_apdm_h5.cpp)
  target_include_directories(${t} PRIVATE ${HDF5_C_INCLUDE_DIRS})
  target_link_libraries(${t} PRIVATE ${HDF5_C_LIBRARIES})
endforeach()
foreach(t fuzz_calibrate_angle fuzz_stream fuzz_apdm_h5 fuzz_read_imu)
  target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(${t} PRIVATE KNEEIMU_MODULE_VERSION="${KNEEIMU_MODULE_VERSION}")
endforeach()

# The seed of fuzz_apdm_h5 (a valid Opal .h5), written by fuzz/run.sh at run time.
add_executable(make_h5_seed make_h5_seed.cpp)
target_include_directories(make_h5_seed PRIVATE ${HDF5_C_INCLUDE_DIRS})
target_link_libraries(make_h5_seed PRIVATE ${HDF5_C_LIBRARIES})
