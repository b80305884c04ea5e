fishmocap_module(NAME imaging LAYER 5
  SOURCES image_io.cc filters.cc draw.cc video_io.cc frame_source.cc observed_contour.cc segmentation.cc blob_association.cc calibration_targets.cc marker_layout.cc water_line.cc scene_check.cc
  PUBLIC_DEPS fishmocap_util fishmocap_camera fishmocap_scene Eigen3::Eigen
  PRIVATE_DEPS ${OpenCV_LIBS} PkgConfig::LIBAV
  TESTS image_io_test.cc video_io_test.cc observed_contour_test.cc frame_source_test.cc segmentation_test.cc blob_association_test.cc calibration_targets_test.cc marker_layout_test.cc water_line_test.cc scene_check_test.cc
  TEST_DEPS fishmocap_synth fishmocap_model ${OpenCV_LIBS})
