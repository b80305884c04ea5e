fishmocap_module(NAME track
  SOURCES kalman.cc
  PUBLIC_DEPS fishmocap_util
  TESTS kalman_test.cc)
