fishmocap_module(NAME synth
  SOURCES tank_tracer.cc mesh_intersector.cc mask_renderer.cc
  PUBLIC_DEPS fishmocap_scene
  PRIVATE_DEPS embree TBB::tbb
  TESTS synth_test.cc)
