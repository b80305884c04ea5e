fishmocap_module(NAME synth LAYER 7
  SOURCES tank_tracer.cc tank_corner_pixels.cc mesh_intersector.cc mask_renderer.cc swim_motion.cc dataset_presets.cc photo_renderer.cc degradations.cc calibration_renderer.cc
  PUBLIC_DEPS fishmocap_scene fishmocap_model fishmocap_imaging
  PRIVATE_DEPS embree TBB::tbb
  TESTS synth_test.cc swim_motion_test.cc photo_renderer_test.cc contour_vs_raytrace_test.cc occlusion_test.cc
  TEST_DEPS ${OpenCV_LIBS} fishmocap_silhouette)
