fishmocap_module(NAME scene LAYER 3
  SOURCES scene.cc tank_points.cc
  PUBLIC_DEPS fishmocap_camera
  PRIVATE_DEPS nlohmann_json::nlohmann_json
  TESTS scene_test.cc tank_points_test.cc
  TEST_DEPS nlohmann_json::nlohmann_json)
