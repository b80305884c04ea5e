// The shared test main: seeds the project's test random generator from
// FISHMOCAP_TEST_SEED (default 1) so that every run is reproducible.
#include <cstdlib>
#include <iostream>

#include <gtest/gtest.h>

#include "fishmocap/testing/test_utils.h"

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  const char* seed = std::getenv("FISHMOCAP_TEST_SEED");
  fishmocap::testing::SeedRandom(seed ? std::strtoul(seed, nullptr, 10) : 1u);
  return RUN_ALL_TESTS();
}
