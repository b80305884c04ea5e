fishmocap_module(NAME synth
  SOURCES tank_tracer.cc mesh_intersector.cc mask_renderer.cc swim_motion.cc dataset_presets.cc
  PUBLIC_DEPS fishmocap_scene fishmocap_model
  PRIVATE_DEPS embree TBB::tbb
  TESTS synth_test.cc swim_motion_test.cc)
