fishmocap_module(NAME model LAYER 4
  SOURCES fish_model.cc fish_rig.cc fish_shape.cc gltf_document.cc gltf_io.cc species.cc model_info.cc
  PUBLIC_DEPS fishmocap_geometry Eigen3::Eigen TinyGLTF::TinyGLTF
  PRIVATE_DEPS fishmocap_util Ceres::ceres
  TESTS fish_model_test.cc fish_rig_test.cc fish_shape_test.cc gltf_document_test.cc gltf_io_test.cc species_test.cc
  TEST_DEPS nlohmann_json::nlohmann_json Ceres::ceres)
