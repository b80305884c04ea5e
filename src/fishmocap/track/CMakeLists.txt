fishmocap_module(NAME track
  SOURCES kalman.cc blob_assignment.cc
  PUBLIC_DEPS fishmocap_util fishmocap_imaging
  TESTS kalman_test.cc blob_assignment_test.cc)
