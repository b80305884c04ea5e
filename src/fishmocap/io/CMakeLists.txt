fishmocap_module(NAME io
  SOURCES results_csv.cc box_plot.cc result_folder.cc gltf_animation.cc bvh_writer.cc kinematics.cc viewer_page.cc export_runs.cc overlay_video.cc
  PUBLIC_DEPS fishmocap_model fishmocap_scene
  PRIVATE_DEPS fishmocap_util fishmocap_imaging TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json
  TESTS results_csv_test.cc box_plot_test.cc result_folder_test.cc gltf_animation_test.cc bvh_writer_test.cc kinematics_test.cc viewer_page_test.cc export_runs_test.cc
  TEST_DEPS fishmocap_synth nlohmann_json::nlohmann_json)
# DefaultThreeBuildDir() looks for three.js in this source tree's node_modules.
target_compile_definitions(fishmocap_io PRIVATE FISHMOCAP_SOURCE_TREE="${PROJECT_SOURCE_DIR}")
