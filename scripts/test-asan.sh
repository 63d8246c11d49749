#!/usr/bin/env bash
# The whole suite under AddressSanitizer + UndefinedBehaviorSanitizer, in build-asan (issue 8).
# .ci/run runs it after scripts/test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh build
# Second configure + build + ctest with -fsanitize=address,undefined (cmake/sanitize.cmake) for every
# target, the kneeimu CLI included, so the tests that run the CLI run the sanitized binary too.
# g++ (already installed by scripts/setup.sh) provides libasan/libubsan. -O1 (ASan's own advice):
# on the 2-core CI machine it builds in 622 s against -O2's 852 s and runs the suite in 228 s against
# 212 s (2026-12-22), so CI is ~3.5 min shorter; line numbers in the reports. No benchmarks (not run by ctest).
# UBSan findings abort (-fno-sanitize-recover); ASan exits 86 so a report is never taken for a
# user-error exit 1 (tests/test_bad_input.cpp checks that too). No test is excluded.
# allocator_may_return_null: a huge malloc returns NULL as it does in production (libhdf5 asks for
# 172 GB on tests/bad_input/h5_header_claims_172gb.h5 and handles NULL) instead of aborting.
export ASAN_OPTIONS="exitcode=86:detect_leaks=1:strict_string_checks=1:check_initialization_order=1:allocator_may_return_null=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export LSAN_OPTIONS="suppressions=$PWD/scripts/lsan.supp:print_suppressions=0"  # libhdf5's own leaks
jobs=$(( $(nproc) < 2 ? $(nproc) : 2 ))
# -g1: line tables only, all a sanitizer report needs for file:line; full -g makes the build far slower.
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DKNEEIMU_SANITIZE=address,undefined \
      "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" \
      -DKNEEIMU_BUILD_BENCH=OFF -DKNEEIMU_BUILD_PYTHON=OFF >/dev/null
cmake --build build-asan -j"$jobs"
ctest --test-dir build-asan --output-on-failure -j"$jobs"
