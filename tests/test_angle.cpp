#include <gtest/gtest.h>
TEST(Stub, Pending) { GTEST_SKIP() << "not written yet"; }
