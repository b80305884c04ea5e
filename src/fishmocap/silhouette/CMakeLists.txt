fishmocap_module(NAME silhouette LAYER 5
  SOURCES model_contour.cc triangle_coverage.cc
  PUBLIC_DEPS fishmocap_camera fishmocap_model
  PRIVATE_DEPS fishmocap_util
  TESTS model_contour_test.cc model_contour_allocation_test.cc triangle_coverage_test.cc
  TEST_DEPS fishmocap_scene)
