fishmocap_module(NAME track
  SOURCES kalman.cc blob_assignment.cc track_status.cc
  PUBLIC_DEPS fishmocap_util fishmocap_imaging
  TESTS kalman_test.cc blob_assignment_test.cc track_status_test.cc)
