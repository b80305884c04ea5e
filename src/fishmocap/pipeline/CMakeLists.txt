fishmocap_module(NAME pipeline
  SOURCES project_points.cc demo.cc
  PUBLIC_DEPS fishmocap_scene
  TESTS project_points_test.cc)
