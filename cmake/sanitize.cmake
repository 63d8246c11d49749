# Sanitizers for every target of the build (issue 8).
#
#   -DKNEEIMU_SANITIZE=address,undefined   ASan + UBSan (what .ci/run uses, in build-asan)
#   -DKNEEIMU_SANITIZE=undefined           UBSan only, ...
#
# The flags go to the compile AND link lines of every target defined after this file is included
# (libraries, the kneeimu CLI, tests, benchmarks, fuzz targets). UBSan findings abort
# (-fno-sanitize-recover=undefined), so a test that trips it fails instead of printing and going on.
# With KNEEIMU_BUILD_FUZZ (clang only) the code is also built with coverage instrumentation
# (-fsanitize=fuzzer-no-link); the fuzz targets add -fsanitize=fuzzer at their own link.
set(KNEEIMU_SANITIZE "" CACHE STRING "Sanitizers for all targets, e.g. address,undefined (empty: none)")
option(KNEEIMU_BUILD_FUZZ "Build the libFuzzer targets in fuzz/ (clang only)" OFF)

set(_kneeimu_san "${KNEEIMU_SANITIZE}")
if(KNEEIMU_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "KNEEIMU_BUILD_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  if(_kneeimu_san STREQUAL "")
    set(_kneeimu_san "address,undefined")
  endif()
  set(_kneeimu_san "fuzzer-no-link,${_kneeimu_san}")
endif()

if(NOT _kneeimu_san STREQUAL "")
  message(STATUS "kneeimu: sanitizers -fsanitize=${_kneeimu_san}")
  set(_kneeimu_san_flags -fsanitize=${_kneeimu_san} -fno-omit-frame-pointer)
  if(_kneeimu_san MATCHES "undefined")
    list(APPEND _kneeimu_san_flags -fno-sanitize-recover=undefined)
  endif()
  add_compile_options(${_kneeimu_san_flags})
  add_link_options(${_kneeimu_san_flags})
endif()
