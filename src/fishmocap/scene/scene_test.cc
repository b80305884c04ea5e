#include <gtest/gtest.h>
TEST(Placeholder, Nominal) {}
