fishmocap_module(NAME geometry LAYER 1
  SOURCES ray.cc
  PUBLIC_DEPS fishmocap_util Eigen3::Eigen
  TESTS geometry_test.cc)
