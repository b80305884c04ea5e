fishmocap_module(NAME fit
  SOURCES observed_contour.cc contour_residual.cc fit_frame.cc scene_refinement.cc
  PUBLIC_DEPS fishmocap_silhouette fishmocap_scene
  PRIVATE_DEPS fishmocap_util Ceres::ceres nanoflann::nanoflann
  TESTS observed_contour_test.cc fit_test.cc
  TEST_DEPS fishmocap_synth)
