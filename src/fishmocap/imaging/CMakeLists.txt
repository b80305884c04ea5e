fishmocap_module(NAME imaging
  SOURCES image_io.cc filters.cc draw.cc video_io.cc calibration_targets.cc
  PUBLIC_DEPS fishmocap_util fishmocap_camera Eigen3::Eigen
  PRIVATE_DEPS ${OpenCV_LIBS}
  TESTS image_io_test.cc video_io_test.cc calibration_targets_test.cc)
