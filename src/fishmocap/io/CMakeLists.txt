fishmocap_module(NAME io
  SOURCES results_csv.cc box_plot.cc result_folder.cc gltf_animation.cc bvh_writer.cc kinematics.cc viewer_page.cc export_runs.cc overlay_video.cc html_text.cc pick_page.cc
  PUBLIC_DEPS fishmocap_model fishmocap_scene
  PRIVATE_DEPS fishmocap_util fishmocap_imaging TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json
  TESTS results_csv_test.cc box_plot_test.cc result_folder_test.cc gltf_animation_test.cc bvh_writer_test.cc kinematics_test.cc viewer_page_test.cc export_runs_test.cc pick_page_test.cc
  TEST_DEPS fishmocap_synth nlohmann_json::nlohmann_json)
# DefaultThreeBuildDir() looks for three.js in this source tree's node_modules.
target_compile_definitions(fishmocap_io PRIVATE FISHMOCAP_SOURCE_TREE="${PROJECT_SOURCE_DIR}")
# The pick page (pick_page.html) is compiled in as a string; editing it
# re-runs CMake.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/pick_page.html FISHMOCAP_PICK_PAGE_HTML)
configure_file(pick_page_html.cc.in ${CMAKE_CURRENT_BINARY_DIR}/pick_page_html.cc @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS pick_page.html pick_page_html.cc.in)
target_sources(fishmocap_io PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/pick_page_html.cc)
