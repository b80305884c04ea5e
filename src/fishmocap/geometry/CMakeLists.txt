fishmocap_module(NAME geometry
  SOURCES ray.cc
  PUBLIC_DEPS fishmocap_util Eigen3::Eigen
  TESTS geometry_test.cc)
