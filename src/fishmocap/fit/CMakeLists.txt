fishmocap_module(NAME fit
  SOURCES contour_residual.cc fit_frame.cc
  PUBLIC_DEPS fishmocap_silhouette fishmocap_scene fishmocap_imaging
  PRIVATE_DEPS fishmocap_util Ceres::ceres nanoflann::nanoflann
  TESTS fit_test.cc
  TEST_DEPS fishmocap_synth)
