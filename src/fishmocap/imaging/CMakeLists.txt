fishmocap_module(NAME imaging
  SOURCES image_io.cc filters.cc
  PUBLIC_DEPS fishmocap_util
  PRIVATE_DEPS ${OpenCV_LIBS}
  TESTS image_io_test.cc)
