fishmocap_module(NAME track LAYER 7
  SOURCES kalman.cc blob_assignment.cc track_status.cc fish_tracker.cc track_lifecycle.cc shoal_tracker.cc
  PUBLIC_DEPS fishmocap_util fishmocap_imaging fishmocap_fit fishmocap_model fishmocap_silhouette fishmocap_scene TBB::tbb
  TESTS kalman_test.cc blob_assignment_test.cc track_status_test.cc fish_tracker_test.cc track_lifecycle_test.cc shoal_tracker_test.cc
  TEST_DEPS fishmocap_fit_test_support fishmocap_synth)
