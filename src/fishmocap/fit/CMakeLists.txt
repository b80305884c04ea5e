fishmocap_module(NAME fit LAYER 6
  SOURCES nearest_neighbour_index.cc contour_residual.cc fit_frame.cc initialisation_database.cc scene_refinement.cc camera_from_points.cc shape_estimation.cc
  PUBLIC_DEPS fishmocap_silhouette fishmocap_scene
  PRIVATE_DEPS fishmocap_util Ceres::ceres nanoflann::nanoflann TBB::tbb
  TESTS camera_from_points_test.cc nearest_neighbour_index_test.cc fit_test.cc initialisation_database_test.cc contour_residual_allocation_test.cc shape_estimation_test.cc
  TEST_DEPS fishmocap_fit_test_support fishmocap_imaging)

if(FISHMOCAP_BUILD_TESTS)
  # Ray-traced observations for the tests (synth sits above fit: tests only).
  add_library(fishmocap_fit_test_support STATIC ray_traced_contours.cc)
  target_link_libraries(fishmocap_fit_test_support PUBLIC fishmocap_fit fishmocap_synth fishmocap_imaging)
endif()
