fishmocap_module(NAME io LAYER 8
  SOURCES results_csv.cc box_plot.cc result_folder.cc gltf_animation.cc bvh_writer.cc kinematics.cc viewer_page.cc motion_plots.cc report_page.cc export_runs.cc overlay_video.cc html_text.cc pick_page.cc calibration_files.cc
  PUBLIC_DEPS fishmocap_model fishmocap_scene fishmocap_track fishmocap_fit fishmocap_imaging
  PRIVATE_DEPS fishmocap_util TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json
  TESTS results_csv_test.cc box_plot_test.cc result_folder_test.cc gltf_animation_test.cc bvh_writer_test.cc kinematics_test.cc viewer_page_test.cc report_page_test.cc export_runs_test.cc pick_page_test.cc calibration_files_test.cc
  TEST_DEPS fishmocap_synth nlohmann_json::nlohmann_json)
# three.js for `fishmocap view` (DefaultThreeBuildDir, docs/exports.md): found
# at run time in share/fishmocap/three/ of the nearest folder above the running
# executable that has it. In the build folder that is a link to this source
# tree's node_modules/three (npm install, package.json); `cmake --install`
# copies the files the page embeds (viewer_page.cc: the two build files and
# LoaderFiles()) below the prefix, beside bin/fishmocap.
set(three_package ${PROJECT_SOURCE_DIR}/node_modules/three)
set(three_share ${CMAKE_BINARY_DIR}/share/fishmocap/three)
if(NOT IS_SYMLINK ${three_share})
  file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share/fishmocap)
  file(CREATE_LINK ${three_package} ${three_share} SYMBOLIC)
endif()
if(EXISTS ${three_package}/build/three.module.js)
  install(FILES ${three_package}/build/three.module.js ${three_package}/build/three.core.js
          DESTINATION share/fishmocap/three/build)
  install(FILES ${three_package}/examples/jsm/loaders/GLTFLoader.js DESTINATION share/fishmocap/three/examples/jsm/loaders)
  install(FILES ${three_package}/examples/jsm/utils/BufferGeometryUtils.js
                ${three_package}/examples/jsm/utils/SkeletonUtils.js DESTINATION share/fishmocap/three/examples/jsm/utils)
  install(FILES ${three_package}/LICENSE DESTINATION share/fishmocap/three)
endif()
# Page files compiled in as string constants: fishmocap_embed_text(FILE SYMBOL)
# defines `const char* const fishmocap::SYMBOL` holding FILE's text (declared
# extern where it is used); editing FILE re-runs CMake. FILE must not contain
# ")fishmocap_page".
function(fishmocap_embed_text file symbol)
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/${file} EMBED_TEXT)
  set(EMBED_SOURCE ${file})
  set(EMBED_SYMBOL ${symbol})
  configure_file(embedded_text.cc.in ${CMAKE_CURRENT_BINARY_DIR}/${file}.cc @ONLY)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${file} embedded_text.cc.in)
  target_sources(fishmocap_io PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/${file}.cc)
endfunction()
fishmocap_embed_text(pick_page.html kPickPageHtml)
fishmocap_embed_text(viewer_page.js kViewerPageJs)
fishmocap_embed_text(motion_plots.js kMotionPlotsJs)
fishmocap_embed_text(report_page.js kReportPageJs)
