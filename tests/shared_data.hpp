// Test helper: locating ../shared, skipping with a message where it is absent.
#pragma once

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace kneeimu::test {

inline std::string shared_path(const std::string& rel) {
    return std::string(KNEEIMU_SHARED_DIR) + "/" + rel;
}

}  // namespace kneeimu::test

/// Skips the current test (with the reason) when a file under ../shared is absent.
#define KNEEIMU_REQUIRE_SHARED(rel)                                                         \
    do {                                                                                    \
        if (!std::filesystem::exists(::kneeimu::test::shared_path(rel)))                    \
            GTEST_SKIP() << "../shared absent (" << ::kneeimu::test::shared_path(rel)       \
                         << "): real-data test skipped";                                    \
    } while (0)
