fishmocap_module(NAME imaging
  SOURCES image_io.cc filters.cc draw.cc video_io.cc
  PUBLIC_DEPS fishmocap_util Eigen3::Eigen
  PRIVATE_DEPS ${OpenCV_LIBS}
  TESTS image_io_test.cc video_io_test.cc)
